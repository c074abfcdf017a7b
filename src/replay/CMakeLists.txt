# Replay of recorded RGB-D sequences and the planner as a service (docs/REPLAY.md). Images are
# encoded and decoded by sim's image I/O (OpenCV stays there).
#
# Two libraries: the recording layout's reader and writer (nbvgrasp_replay_io) sit below the loop,
# so that the simulated trial can record in it; the pipeline, replay and serve (nbvgrasp_replay) sit
# above the loop, whose planner they run.
nbvgrasp_add_module(replay_io
  SOURCES
    image_codec.cpp
    json_util.cpp
    recording.cpp
  DEPS nbvgrasp_core nbvgrasp_sim nbvgrasp_perception nbvgrasp_planning nbvgrasp_calib
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
nbvgrasp_add_module(replay
  SOURCES
    pipeline.cpp
    serve.cpp
    session.cpp
  DEPS nbvgrasp_replay_io nbvgrasp_loop nbvgrasp_core nbvgrasp_perception nbvgrasp_planning nbvgrasp_grasp nbvgrasp_robot
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
