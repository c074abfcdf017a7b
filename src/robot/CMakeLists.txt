nbvgrasp_add_module(robot
  SOURCES
    cartesian_controller.cpp
    panda_model.cpp
    robot_description.cpp
  DEPS nbvgrasp_core
  PRIVATE_DEPS ${NBVGRASP_YAML_TARGET})
