# The closed loop of the paper's Fig. 2: the planner's tick (map, grasps, stability, x_d), the motion
# toward x_d, the simulated trial and its record.
nbvgrasp_add_module(loop
  SOURCES
    active_grasp_planner.cpp
    arm_reachability.cpp
    map_pictures.cpp
    trial.cpp
    view_motion.cpp
  DEPS nbvgrasp_physics nbvgrasp_records nbvgrasp_sim nbvgrasp_robot nbvgrasp_planning nbvgrasp_grasp nbvgrasp_eval nbvgrasp_replay_io
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
