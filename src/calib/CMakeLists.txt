# Calibration files (camera intrinsics YAML, recordings, calibration results) always; the solvers
# (board detection with OpenCV, hand-eye initial guess, Ceres refinement, synthetic recordings) with
# NBVGRASP_WITH_CALIB.
set(NBVGRASP_CALIB_SOURCES calibration_io.cpp hand_eye_method.cpp recording.cpp yaml_util.cpp)
set(NBVGRASP_CALIB_PRIVATE_DEPS ${NBVGRASP_YAML_TARGET})
if(NBVGRASP_WITH_CALIB)
  list(APPEND NBVGRASP_CALIB_SOURCES board_detection.cpp hand_eye.cpp refinement.cpp synthetic.cpp)
  list(APPEND NBVGRASP_CALIB_PRIVATE_DEPS Ceres::ceres ${OpenCV_LIBS})
endif()
nbvgrasp_add_module(calib
  SOURCES ${NBVGRASP_CALIB_SOURCES}
  DEPS nbvgrasp_core
  PRIVATE_DEPS ${NBVGRASP_CALIB_PRIVATE_DEPS})
