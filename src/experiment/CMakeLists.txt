# Experiments: specs, sweeps, sharding, worker processes and the runner of many trials.
nbvgrasp_add_module(experiment
  SOURCES
    experiment.cpp
    grasp_data.cpp
    worker_processes.cpp
  DEPS nbvgrasp_loop nbvgrasp_sim
  PRIVATE_DEPS TBB::tbb nlohmann_json::nlohmann_json ${NBVGRASP_YAML_TARGET})
