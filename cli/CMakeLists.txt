add_executable(nbvgrasp
  main.cpp
  objects_command.cpp)
target_link_libraries(nbvgrasp PRIVATE nbvgrasp_core nbvgrasp_eval CLI11::CLI11 nlohmann_json::nlohmann_json)
nbvgrasp_warnings(nbvgrasp)
