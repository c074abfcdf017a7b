add_executable(nbvgrasp
  main.cpp
  render_command.cpp
  eval_command.cpp
  experiment_command.cpp
  report_command.cpp
  scene_command.cpp
  grasp_command.cpp
  compare_backends_command.cpp
  replay_command.cpp
  serve_command.cpp
  graspability_command.cpp
  grasp_data_command.cpp
  grasp_model_command.cpp
  trial_command.cpp
  objects_command.cpp)
target_link_libraries(nbvgrasp PRIVATE nbvgrasp_core nbvgrasp_eval CLI11::CLI11 nlohmann_json::nlohmann_json)
target_link_libraries(nbvgrasp PRIVATE nbvgrasp_sim nbvgrasp_physics nbvgrasp_records nbvgrasp_loop nbvgrasp_experiment)
target_link_libraries(nbvgrasp PRIVATE nbvgrasp_calib nbvgrasp_robot)
target_link_libraries(nbvgrasp PRIVATE nbvgrasp_backends)
target_link_libraries(nbvgrasp PRIVATE nbvgrasp_replay)
if(NBVGRASP_WITH_CALIB)
  target_sources(nbvgrasp PRIVATE calibrate_command.cpp)
  target_compile_definitions(nbvgrasp PRIVATE NBVGRASP_WITH_CALIB=1)
endif()
nbvgrasp_warnings(nbvgrasp)
