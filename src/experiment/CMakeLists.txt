# Experiments: specs, sweeps, sharding, worker processes and the runner of many trials; the engine
# comparison (the same grasps on every engine) and the ground-truth oracle grasps it uses.
nbvgrasp_add_module(experiment
  SOURCES
    backend_comparison.cpp
    expansion.cpp
    grasp_data.cpp
    grasp_data_features.cpp
    grasp_model_report.cpp
    oracle_grasps.cpp
    output_files.cpp
    runner.cpp
    scene_provider.cpp
    shard.cpp
    spec_parser.cpp
    worker_processes.cpp
  DEPS nbvgrasp_loop
  PRIVATE_DEPS TBB::tbb nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs opencv_imgproc ${NBVGRASP_YAML_TARGET})
