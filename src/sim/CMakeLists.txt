# The simulated world and sensor, the physics interface and grasp executor, records and report:
# scenes, the RGB-D renderer, depth noise and image I/O (OpenCV only inside image_io.cpp).
nbvgrasp_add_module(sim
  SOURCES
    backend_comparison.cpp
    depth_noise.cpp
    grasp_executor.cpp
    grasp_model_report.cpp
    image_io.cpp
    oracle_grasps.cpp
    physics_backend.cpp
    report.cpp
    results_file.cpp
    rgbd_renderer.cpp
    scene.cpp
    scene_generator.cpp
  DEPS nbvgrasp_core nbvgrasp_robot nbvgrasp_perception nbvgrasp_planning nbvgrasp_grasp nbvgrasp_eval
  PRIVATE_DEPS TBB::tbb nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs opencv_imgproc ${NBVGRASP_YAML_TARGET})
