# Grasp detection (paper section 2.3): detectors on the TSDF, the semantic grasp filter, the stability window.
nbvgrasp_add_module(grasp
  SOURCES
    antipodal_detector.cpp
    grasp.cpp
    grasp_detector.cpp
    grasp_filter.cpp
  DEPS nbvgrasp_perception)
