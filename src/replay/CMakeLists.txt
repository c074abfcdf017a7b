# Replay of recorded RGB-D sequences and the planner as a service (docs/REPLAY.md). OpenCV only
# inside image_codec.cpp.
nbvgrasp_add_module(replay
  SOURCES
    image_codec.cpp
    json_util.cpp
    pipeline.cpp
    recording.cpp
    serve.cpp
    session.cpp
  DEPS nbvgrasp_core nbvgrasp_perception nbvgrasp_planning nbvgrasp_grasp nbvgrasp_robot nbvgrasp_calib
  PRIVATE_DEPS nlohmann_json::nlohmann_json opencv_core opencv_imgcodecs)
