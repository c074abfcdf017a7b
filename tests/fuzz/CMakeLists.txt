# libFuzzer targets, one per user-fed loader (docs/RELIABILITY.md; run them with scripts/fuzz.sh).
# Only the sources a loader needs are compiled (with coverage and sanitizers, see the top-level
# NBVGRASP_BUILD_FUZZERS), not the whole module, so that the fuzz build stays small.

set(NBVGRASP_SRC ${PROJECT_SOURCE_DIR}/src)

# Loader sources of modules whose full libraries pull in heavy dependencies (CGAL, Ceres, engines).
add_library(nbvgrasp_fuzz_scene STATIC ${NBVGRASP_SRC}/sim/scene.cpp)
target_link_libraries(nbvgrasp_fuzz_scene PUBLIC nbvgrasp_core PRIVATE nlohmann_json::nlohmann_json)

add_library(nbvgrasp_fuzz_calib STATIC ${NBVGRASP_SRC}/calib/recording.cpp ${NBVGRASP_SRC}/calib/yaml_util.cpp
                                       ${NBVGRASP_SRC}/calib/calibration_io.cpp ${NBVGRASP_SRC}/calib/hand_eye_method.cpp)
target_link_libraries(nbvgrasp_fuzz_calib PUBLIC nbvgrasp_core ${NBVGRASP_YAML_TARGET})
target_compile_options(nbvgrasp_fuzz_calib PRIVATE -ffunction-sections -fdata-sections)

add_library(nbvgrasp_fuzz_perception STATIC ${NBVGRASP_SRC}/perception/detector.cpp)
target_link_libraries(nbvgrasp_fuzz_perception PUBLIC nbvgrasp_core
                      PRIVATE opencv_core opencv_imgcodecs nlohmann_json::nlohmann_json)

# The report and its JSONL reader (results_file.cpp), without the experiment runner.
add_library(nbvgrasp_fuzz_report STATIC ${NBVGRASP_SRC}/records/report.cpp ${NBVGRASP_SRC}/records/results_file.cpp)
target_link_libraries(nbvgrasp_fuzz_report PUBLIC nbvgrasp_core
                      PRIVATE nlohmann_json::nlohmann_json opencv_core opencv_imgproc
                              opencv_imgcodecs)

# CGAL's polygon-soup reader behind `objects prepare` (STL); one heavy translation unit.
add_library(nbvgrasp_fuzz_meshprep STATIC ${NBVGRASP_SRC}/eval/mesh_preparation.cpp)
target_compile_options(nbvgrasp_fuzz_meshprep PRIVATE -ffunction-sections -fdata-sections)
target_link_libraries(nbvgrasp_fuzz_meshprep PUBLIC nbvgrasp_core PRIVATE CGAL::CGAL nlohmann_json::nlohmann_json)

# The recording and TUM readers without the pipeline (the serve target links the full library).
add_library(nbvgrasp_fuzz_replay STATIC ${NBVGRASP_SRC}/replay/recording.cpp ${NBVGRASP_SRC}/replay/json_util.cpp
                                        ${NBVGRASP_SRC}/replay/image_codec.cpp ${NBVGRASP_SRC}/sim/image_io.cpp)
target_link_libraries(nbvgrasp_fuzz_replay PUBLIC nbvgrasp_core nbvgrasp_fuzz_calib nbvgrasp_fuzz_perception
                      PRIVATE nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs)
target_compile_options(nbvgrasp_fuzz_replay PRIVATE -ffunction-sections -fdata-sections)

foreach(lib nbvgrasp_fuzz_replay nbvgrasp_fuzz_meshprep nbvgrasp_fuzz_scene nbvgrasp_fuzz_calib nbvgrasp_fuzz_perception nbvgrasp_fuzz_report)
  target_include_directories(${lib} PUBLIC ${PROJECT_SOURCE_DIR}/include)
endforeach()

# nbvgrasp_add_fuzzer(<name> <libs...>) -> executable fuzz_<name> from fuzz_<name>.cpp.
function(nbvgrasp_add_fuzzer name)
  add_executable(fuzz_${name} fuzz_${name}.cpp)
  target_link_libraries(fuzz_${name} PRIVATE ${ARGN})
  target_include_directories(fuzz_${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  nbvgrasp_warnings(fuzz_${name})
endfunction()

nbvgrasp_add_fuzzer(scene nbvgrasp_fuzz_scene)
nbvgrasp_add_fuzzer(config nbvgrasp_core)
nbvgrasp_add_fuzzer(mesh_ply nbvgrasp_core)
nbvgrasp_add_fuzzer(mesh_obj nbvgrasp_core)
nbvgrasp_add_fuzzer(mesh_stl nbvgrasp_fuzz_meshprep)
target_link_options(fuzz_mesh_stl PRIVATE -fuse-ld=lld -Wl,--gc-sections)
nbvgrasp_add_fuzzer(calib_yaml nbvgrasp_fuzz_calib)
nbvgrasp_add_fuzzer(poses_csv nbvgrasp_fuzz_calib)
nbvgrasp_add_fuzzer(detections nbvgrasp_fuzz_perception)
nbvgrasp_add_fuzzer(results_jsonl nbvgrasp_fuzz_report)
nbvgrasp_add_fuzzer(replay_recording nbvgrasp_fuzz_replay)
nbvgrasp_add_fuzzer(tum nbvgrasp_fuzz_replay)
nbvgrasp_add_fuzzer(serve_message nbvgrasp_replay nlohmann_json::nlohmann_json)
target_link_options(fuzz_replay_recording PRIVATE -fuse-ld=lld -Wl,--gc-sections)
target_link_options(fuzz_tum PRIVATE -fuse-ld=lld -Wl,--gc-sections)
target_link_options(fuzz_calib_yaml PRIVATE -fuse-ld=lld -Wl,--gc-sections)
target_link_options(fuzz_poses_csv PRIVATE -fuse-ld=lld -Wl,--gc-sections)

add_custom_target(fuzzers DEPENDS fuzz_scene fuzz_config fuzz_mesh_ply fuzz_mesh_obj fuzz_mesh_stl fuzz_calib_yaml fuzz_poses_csv
                                  fuzz_detections fuzz_results_jsonl fuzz_replay_recording fuzz_tum
                                  fuzz_serve_message)
