# Simulation: scenes, the RGB-D renderer, depth noise and image I/O (OpenCV only inside image_io.cpp).
nbvgrasp_add_module(sim
  SOURCES
    depth_noise.cpp
    grasp_executor.cpp
    image_io.cpp
    physics_backend.cpp
    rgbd_renderer.cpp
    scene.cpp
  DEPS nbvgrasp_core nbvgrasp_robot
  PRIVATE_DEPS nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs)
