#pragma once

// Eye-in-hand calibration: the camera pose on the flange (T_flange_camera) and the board pose in
// the robot base (T_base_board), first from OpenCV's closed-form hand-eye methods, then refined
// with Ceres by minimising the reprojection error of every board corner of every frame.

#include <string>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/calib/board_detection.hpp"
#include "nbvgrasp/calib/recording.hpp"

namespace nbvgrasp::calib {

/// cv::calibrateHandEye's methods.
enum class HandEyeMethod { kTsai, kPark, kHoraud, kAndreff, kDaniilidis };

const char* to_string(HandEyeMethod method);
/// "tsai", "park", "horaud", "andreff", "daniilidis"; NotFoundError otherwise.
HandEyeMethod parse_hand_eye_method(const std::string& name);
const std::vector<HandEyeMethod>& all_hand_eye_methods();

/// A closed-form estimate: T_flange_camera from cv::calibrateHandEye, T_base_board as the average
/// of T_base_flange * T_flange_camera * T_camera_board over the frames (chordal rotation mean,
/// per-axis median translation), and the reprojection RMS this pair gives over all corners.
struct HandEyeEstimate {
  HandEyeMethod method = HandEyeMethod::kTsai;
  Pose T_flange_camera = Pose::Identity();
  Pose T_base_board = Pose::Identity();
  double rms_px = 0;
};

/// Needs at least 3 frames; InfeasibleError otherwise or when OpenCV returns a non-finite result.
HandEyeEstimate initial_hand_eye(const std::vector<FrameObservation>& frames,
                                 const CameraModel& camera, HandEyeMethod method);

struct CalibrationOptions {
  /// Initial value. Park by default: Tsai's Rodrigues parametrisation degrades when frames differ
  /// by rotations near 180 degrees (several mm off on the synthetic recordings).
  HandEyeMethod method = HandEyeMethod::kPark;
  bool refine_intrinsics = false;  ///< also refine fx, fy, cx, cy, k1, k2 (p1, p2, k3 stay fixed)
  double huber_px = 1.0;           ///< Huber loss scale
  /// A frame is an outlier when its RMS exceeds max(outlier_factor * median frame RMS,
  /// outlier_min_px).
  double outlier_factor = 3.0;
  double outlier_min_px = 2.0;
  int max_rounds = 5;   ///< solve / flag / re-solve rounds until the outlier set stops changing
  int min_inliers = 3;  ///< never flag frames below this many inliers
  int max_iterations = 100;
  DetectionOptions detection;
};

struct FrameResidual {
  std::string frame;
  int corners = 0;
  double rms_px = 0;  ///< final reprojection RMS of the frame (also for outliers)
  bool outlier = false;
};

struct CalibrationResult {
  Pose T_flange_camera = Pose::Identity();
  Pose T_base_board = Pose::Identity();
  CameraModel camera;  ///< intrinsics used: the recording's, or the refined ones
  bool intrinsics_refined = false;
  HandEyeEstimate initial;  ///< the chosen method's estimate on the final inlier frames
  std::vector<HandEyeEstimate> methods;  ///< every cv::calibrateHandEye method on the same frames
  std::vector<FrameResidual> frames;     ///< every detected frame
  std::vector<std::string> outliers;
  std::vector<SkippedFrame> skipped;
  double rms_px = 0;               ///< over all corners of the inlier frames
  double median_frame_rms_px = 0;  ///< over inlier frames
  double max_frame_rms_px = 0;     ///< over inlier frames
  double outlier_threshold_px = 0;
  int corners_used = 0;
  /// 1-sigma of T_flange_camera from ceres::Covariance, scaled by the residual variance:
  /// translation (m) then rotation (rad, small angles about the flange axes).
  Eigen::Matrix<double, 6, 1> stddev = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  int rounds = 0;
  int iterations = 0;        ///< Ceres iterations over all rounds
  double solve_seconds = 0;  ///< Ceres time over all rounds (detection excluded)
  double detect_seconds = 0;
};

/// The whole pipeline on a recording: detection, PnP, initial hand-eye, Ceres refinement with
/// outlier rounds, covariance. Throws InfeasibleError when fewer than 3 frames are usable.
CalibrationResult calibrate(const Recording& recording, const CalibrationOptions& options = {});

/// The same from detected frames (detection and skipping already done).
CalibrationResult calibrate(const std::vector<FrameObservation>& frames, const CameraModel& camera,
                            const CalibrationOptions& options = {});

/// Reprojection RMS of one frame's corners under the given extrinsic and board pose.
double frame_rms(const FrameObservation& frame, const CameraModel& camera,
                 const Pose& T_flange_camera, const Pose& T_base_board);

}  // namespace nbvgrasp::calib
