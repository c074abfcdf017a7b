# Grasp detection (paper section 2.3): detectors on the TSDF, the semantic grasp filter, the stability window;
# the learned grasp quality (XGBoost, whose headers stay inside grasp_quality_model.cpp).
# VGN's network is its own library so that LibTorch's headers and flags reach one source file only.
add_library(nbvgrasp_grasp_vgn_network STATIC vgn_network.cpp)
target_include_directories(nbvgrasp_grasp_vgn_network PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                                            $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
nbvgrasp_install_library(nbvgrasp_grasp_vgn_network grasp_vgn_network)
target_link_libraries(nbvgrasp_grasp_vgn_network PUBLIC nbvgrasp_perception)
nbvgrasp_warnings(nbvgrasp_grasp_vgn_network)
if(NBVGRASP_HAVE_TORCH)
  target_link_libraries(nbvgrasp_grasp_vgn_network PRIVATE torch)
  target_compile_definitions(nbvgrasp_grasp_vgn_network PRIVATE NBVGRASP_HAVE_TORCH=1)
endif()

nbvgrasp_add_module(grasp
  SOURCES
    antipodal_detector.cpp
    candidate_sampler.cpp
    learned_candidates.cpp
    learned_detector.cpp
    learned_features.cpp
    grasp.cpp
    grasp_detector.cpp
    grasp_dataset.cpp
    grasp_filter.cpp
    grasp_quality_metrics.cpp
    grasp_quality_model.cpp
    label_agreement.cpp
    vgn_detector.cpp
  DEPS nbvgrasp_perception
  PRIVATE_DEPS nbvgrasp_grasp_vgn_network nbvgrasp_xgboost nlohmann_json::nlohmann_json)
