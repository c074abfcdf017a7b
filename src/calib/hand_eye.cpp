// Closed-form hand-eye initial values (OpenCV) and board pose averaging.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/calib3d.hpp>

#include "nbvgrasp/calib/hand_eye.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "opencv_util.hpp"

namespace nbvgrasp::calib {

namespace {

cv::HandEyeCalibrationMethod to_cv(HandEyeMethod m) {
  switch (m) {
    case HandEyeMethod::kTsai:
      return cv::CALIB_HAND_EYE_TSAI;
    case HandEyeMethod::kPark:
      return cv::CALIB_HAND_EYE_PARK;
    case HandEyeMethod::kHoraud:
      return cv::CALIB_HAND_EYE_HORAUD;
    case HandEyeMethod::kAndreff:
      return cv::CALIB_HAND_EYE_ANDREFF;
    case HandEyeMethod::kDaniilidis:
      return cv::CALIB_HAND_EYE_DANIILIDIS;
  }
  return cv::CALIB_HAND_EYE_TSAI;
}

cv::Mat rotation_mat(const Pose& T) {
  cv::Mat R(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R.at<double>(r, c) = T.linear()(r, c);
  return R;
}

cv::Mat translation_mat(const Pose& T) {
  cv::Mat t(3, 1, CV_64F);
  for (int r = 0; r < 3; ++r) t.at<double>(r) = T.translation()(r);
  return t;
}

Eigen::Matrix3d project_to_so3(const Eigen::Matrix3d& M) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const std::size_t n = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + n, v.end());
  double m = v[n];
  if (v.size() % 2 == 0) m = 0.5 * (m + *std::max_element(v.begin(), v.begin() + n));
  return m;
}

/// Robust mean of poses: chordal rotation mean of the poses within 3x the median angular deviation
/// of a first mean (at least 2 degrees), per-axis median translation.
Pose average_poses(const std::vector<Pose>& poses) {
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const auto& T : poses) sum += T.linear();
  Eigen::Matrix3d R = project_to_so3(sum);
  std::vector<double> dev;
  for (const auto& T : poses) dev.push_back(Eigen::AngleAxisd(R.transpose() * T.linear()).angle());
  const double limit = std::max(3.0 * median(dev), 2.0 * M_PI / 180.0);
  sum.setZero();
  for (std::size_t i = 0; i < poses.size(); ++i)
    if (dev[i] <= limit) sum += poses[i].linear();
  if (sum.norm() > 0) R = project_to_so3(sum);
  Pose out = Pose::Identity();
  out.linear() = R;
  for (int a = 0; a < 3; ++a) {
    std::vector<double> v;
    for (const auto& T : poses) v.push_back(T.translation()(a));
    out.translation()(a) = median(v);
  }
  return out;
}

}  // namespace

double frame_rms(const FrameObservation& f, const CameraModel& camera, const Pose& X,
                 const Pose& B) {
  const Pose T_camera_board = X.inverse() * f.T_base_flange.inverse() * B;
  double sum = 0;
  for (std::size_t i = 0; i < f.board_points.size(); ++i) {
    const Eigen::Vector3d p = T_camera_board * f.board_points[i];
    if (p.z() <= 1e-6) return std::numeric_limits<double>::infinity();
    sum += (camera.project(p) - f.image_points[i]).squaredNorm();
  }
  return std::sqrt(sum / std::max<std::size_t>(1, f.board_points.size()));
}

HandEyeEstimate initial_hand_eye(const std::vector<FrameObservation>& frames,
                                 const CameraModel& camera, HandEyeMethod method) {
  if (frames.size() < 3)
    throw InfeasibleError(
        "hand-eye calibration needs at least 3 frames with a detected board, got " +
        std::to_string(frames.size()));
  std::vector<cv::Mat> R_g2b, t_g2b, R_t2c, t_t2c;
  for (const auto& f : frames) {
    R_g2b.push_back(rotation_mat(f.T_base_flange));
    t_g2b.push_back(translation_mat(f.T_base_flange));
    R_t2c.push_back(rotation_mat(f.T_camera_board));
    t_t2c.push_back(translation_mat(f.T_camera_board));
  }
  cv::Mat R, t;
  try {
    cv::calibrateHandEye(R_g2b, t_g2b, R_t2c, t_t2c, R, t, to_cv(method));
  } catch (const cv::Exception& e) {
    throw InfeasibleError(std::string("cv::calibrateHandEye (") + to_string(method) +
                          ") failed: " + e.what());
  }
  HandEyeEstimate est;
  est.method = method;
  Eigen::Matrix3d Rm;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) Rm(r, c) = R.at<double>(r, c);
    est.T_flange_camera.translation()(r) = t.at<double>(r);
  }
  if (!Rm.allFinite() || !est.T_flange_camera.translation().allFinite())
    throw InfeasibleError(
        std::string("cv::calibrateHandEye (") + to_string(method) +
        ") returned a non-finite result (too little rotation between the frames?)");
  est.T_flange_camera.linear() = project_to_so3(Rm);
  std::vector<Pose> boards;
  for (const auto& f : frames)
    boards.push_back(f.T_base_flange * est.T_flange_camera * f.T_camera_board);
  est.T_base_board = average_poses(boards);
  double sum = 0;
  std::size_t n = 0;
  for (const auto& f : frames) {
    const double r = frame_rms(f, camera, est.T_flange_camera, est.T_base_board);
    sum += r * r * static_cast<double>(f.board_points.size());
    n += f.board_points.size();
  }
  est.rms_px = std::sqrt(sum / std::max<std::size_t>(1, n));
  return est;
}

}  // namespace nbvgrasp::calib
