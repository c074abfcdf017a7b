#pragma once

// A hand-eye calibration recording on disk: camera intrinsics, board description, flange poses and
// images. The format is documented in docs/CALIBRATION.md.

#include <array>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/camera.hpp"
#include "nbvgrasp/core/geometry.hpp"

namespace nbvgrasp::calib {

/// Pinhole intrinsics plus OpenCV's "plumb_bob" distortion (k1, k2, p1, p2, k3), as in a ROS
/// camera_info file. All-zero coefficients mean an ideal pinhole camera.
struct CameraModel {
  PinholeIntrinsics intrinsics;
  std::array<double, 5> distortion{};  ///< k1, k2, p1, p2, k3

  bool has_distortion() const;
  /// Distorted pixel coordinates of a camera-frame point (OpenCV's projectPoints model); z > 0.
  Eigen::Vector2d project(const Eigen::Vector3d& p_camera) const;
  /// Ideal normalised coordinates (x/z, y/z) of a distorted pixel: the inverse of project() up to
  /// depth, by fixed-point iteration (accurate for the moderate distortion of depth cameras).
  Eigen::Vector2d undistort(const Eigen::Vector2d& pixel) const;
};

enum class BoardType { kCharuco, kChessboard };

/// Calibration target. The board frame has its origin at the outer corner of square (0, 0), x along
/// squares_x, y along squares_y, z = x cross y (into the board for a viewer who sees x right, y
/// down). Inner corner (i, j), i < squares_x - 1, j < squares_y - 1, has id j * (squares_x - 1) + i
/// and lies at
/// ((i + 1) * square_size, (j + 1) * square_size, 0) - OpenCV 4.6's ChArUco numbering, also used
/// for chessboards.
struct BoardSpec {
  BoardType type = BoardType::kCharuco;
  int squares_x = 10;
  int squares_y = 7;
  double square_size = 0.03;                ///< m
  double marker_size = 0.022;               ///< m, ChArUco only
  std::string dictionary = "DICT_5X5_100";  ///< ChArUco only: an OpenCV predefined dictionary name

  /// Throws InputError naming `what` (a file) and the bad field.
  void validate(const std::string& what = "board") const;
  int corner_count() const { return (squares_x - 1) * (squares_y - 1); }
  Eigen::Vector3d corner_position(int id) const;
  /// Outer size (x, y) in metres.
  Eigen::Vector2d size() const { return {squares_x * square_size, squares_y * square_size}; }
};

const char* to_string(BoardType type);

struct RecordingFrame {
  std::string id;      ///< frame id: poses.csv's first column and the image name images/<id>.png
  Pose T_base_flange;  ///< recorded flange pose (robot forward kinematics)
  std::string image_path;
};

/// A frame that took no part in the calibration, and why.
struct SkippedFrame {
  std::string frame;
  std::string reason;
};

struct Recording {
  std::string dir;
  CameraModel camera;
  BoardSpec board;
  std::vector<RecordingFrame> frames;  ///< frames with both a pose and an image, in poses.csv order
  std::vector<SkippedFrame> skipped;   ///< a pose without an image or an image without a pose
};

/// Loads DIR/camera.yaml, DIR/board.yaml, DIR/poses.csv and lists DIR/images/*.png. Missing or
/// malformed files throw InputError naming the file, line and field; frame ids that appear only in
/// poses.csv or only in images/ are listed in `skipped`. Throws InputError when no frame has both.
Recording load_recording(const std::string& dir);

/// The pinhole part of a camera_info camera matrix (row-major [fx, 0, cx, 0, fy, cy, 0, 0, 1], no
/// skew) into `K`, whose width and height are already set; validated. Every InputError starts with
/// `where`; `field` names the matrix in the size message.
void set_camera_matrix(const std::vector<double>& k, PinholeIntrinsics* K, const std::string& where,
                       const std::string& field);

/// ROS camera_info / OpenCV style YAML: image_width, image_height, camera_matrix {rows, cols,
/// data}, distortion_model (plumb_bob or none), distortion_coefficients {rows, cols, data} (0, 4 or
/// 5 values).
CameraModel load_camera_yaml(const std::string& path);
void write_camera_yaml(const CameraModel& camera, const std::string& path);

/// type (charuco | chessboard), squares_x, squares_y, square_size, marker_size, dictionary.
BoardSpec load_board_yaml(const std::string& path);
void write_board_yaml(const BoardSpec& board, const std::string& path);

/// Header `frame,x,y,z,qx,qy,qz,qw`, one T_base_flange per line. Duplicate or unsafe frame ids
/// (anything but letters, digits, '_', '-', '.') throw InputError.
std::vector<std::pair<std::string, Pose>> load_poses_csv(const std::string& path);
void write_poses_csv(const std::vector<std::pair<std::string, Pose>>& poses,
                     const std::string& path);

}  // namespace nbvgrasp::calib
