#pragma once

// The calibration result file (calib.yaml) that `calibrate` writes and trials load
// (`--camera-calibration calib.yaml`).

#include <optional>
#include <string>

#include <Eigen/Core>

#include "nbvgrasp/calib/hand_eye.hpp"

namespace nbvgrasp::calib {

/// Writes the result: T_flange_camera (position, quaternion xyzw, 4x4 matrix, standard deviations),
/// T_base_board, the camera model used, residual statistics (overall and per frame), outliers,
/// skipped frames, the initial and every closed-form estimate, solver statistics. `recording` is
/// informational.
void write_calibration_yaml(const CalibrationResult& result, const std::string& path,
                            const std::string& recording = "");

/// What a consumer of calib.yaml needs.
struct CameraCalibration {
  Pose T_flange_camera = Pose::Identity();
  Pose T_base_board = Pose::Identity();
  /// Set only when the calibration refined the intrinsics; otherwise keep the robot's own model.
  std::optional<CameraModel> camera;
  Eigen::Matrix<double, 6, 1> stddev = Eigen::Matrix<double, 6, 1>::Zero();  ///< m, then rad
  double rms_px = 0;
};

/// Loads a file written by write_calibration_yaml. Throws InputError naming the file and field when
/// it is missing, malformed, or when T_flange_camera's matrix disagrees with its position +
/// quaternion.
CameraCalibration load_camera_calibration(const std::string& path);

}  // namespace nbvgrasp::calib
