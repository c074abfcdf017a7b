nbvgrasp_add_module(calib
  SOURCES
    board_detection.cpp
    calibration_io.cpp
    hand_eye.cpp
    recording.cpp
    refinement.cpp
    synthetic.cpp
    yaml_util.cpp
  DEPS nbvgrasp_core
  PRIVATE_DEPS Ceres::ceres ${OpenCV_LIBS} ${NBVGRASP_YAML_TARGET})
