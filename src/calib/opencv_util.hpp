#pragma once

// Private OpenCV helpers of the calib module (never include from a public header).

#include <string>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/core.hpp>

#include "nbvgrasp/calib/recording.hpp"

namespace nbvgrasp::calib::detail {

/// OpenCV predefined dictionary by name ("DICT_5X5_100"); InputError listing the known names.
cv::Ptr<cv::aruco::Dictionary> dictionary(const std::string& name);
/// The OpenCV 4.6 ChArUco board of a spec; InputError when the dictionary is too small.
cv::Ptr<cv::aruco::CharucoBoard> make_charuco_board(const BoardSpec& board);
cv::Mat camera_matrix(const CameraModel& camera);
cv::Mat distortion_vector(const CameraModel& camera);
Pose pose_from_rvec_tvec(const cv::Mat& rvec, const cv::Mat& tvec);

}  // namespace nbvgrasp::calib::detail
