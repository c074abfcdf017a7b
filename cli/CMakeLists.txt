add_executable(nbvgrasp
  main.cpp
  render_command.cpp
  eval_command.cpp
  objects_command.cpp)
target_link_libraries(nbvgrasp PRIVATE nbvgrasp_core nbvgrasp_eval CLI11::CLI11 nlohmann_json::nlohmann_json)
target_link_libraries(nbvgrasp PRIVATE nbvgrasp_sim)
nbvgrasp_warnings(nbvgrasp)
