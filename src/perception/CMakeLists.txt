# OpenCV (PNG masks of the `files` detector) stays inside detector.cpp.
nbvgrasp_add_module(perception
  SOURCES
    detector.cpp
    semantic_grid.cpp
    tsdf_volume.cpp
  DEPS nbvgrasp_core
  PRIVATE_DEPS opencv_core opencv_imgcodecs nlohmann_json::nlohmann_json)
