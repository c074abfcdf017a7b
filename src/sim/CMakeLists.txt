# The simulated world and sensor: scenes, the RGB-D renderer, depth noise and image I/O (OpenCV only
# inside image_io.cpp).
nbvgrasp_add_module(sim
  SOURCES
    depth_noise.cpp
    image_io.cpp
    rgbd_renderer.cpp
    scene.cpp
  DEPS nbvgrasp_core
  PRIVATE_DEPS nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs)
