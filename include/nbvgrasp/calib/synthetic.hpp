#pragma once

// Synthetic hand-eye recordings with known ground truth: camera poses on a hemisphere above a board
// lying on the table, flange poses through the true extrinsic, rendered board images (board picture
// mapped through the plane homography and the lens model, supersampled, blurred, noisy) and
// recorded flange poses with configurable noise and corrupted frames.

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "nbvgrasp/calib/recording.hpp"
#include "nbvgrasp/core/image.hpp"
#include "nbvgrasp/core/rng.hpp"

namespace nbvgrasp::calib {

/// The eye-in-hand D435 mount of data/robots/panda.yaml expressed on the flange:
/// Rz(-pi/4) (flange to hand) * T(0.05, 0, 0.06) * Rz(pi/2).
Pose default_T_flange_camera();

/// The board of synthetic recordings: ChArUco 14 x 10 squares of 20 mm with 15 mm DICT_4X4_100
/// markers (28 x 20 cm, 117 inner corners). Denser than BoardSpec's default because at 640 x 480
/// and fx = 384 the extrinsic's precision is limited by the corners per view (docs/CALIBRATION.md).
BoardSpec default_synthetic_board();

/// How one board image is rendered.
struct RenderOptions {
  int supersampling = 4;         ///< samples per pixel per axis (box-filtered down)
  double blur_sigma = 0.7;       ///< Gaussian blur after downsampling (px)
  double intensity_noise = 2.0;  ///< additive Gaussian grey-level noise (of 255)
  /// Corner position noise (px, per axis): every square corner of the board picture is displaced in
  /// the image by an independent N(0, sigma) offset (interpolated bilinearly inside each square),
  /// which is how detection noise of a given size is simulated.
  double corner_noise_px = 0.5;
  double background = 128;  ///< grey level of the table around the board
  double black = 25;        ///< grey levels of the printed board
  double white = 230;
};

/// Renders the board seen from T_camera_board. Deterministic given the generator state.
Image<std::uint8_t> render_board_view(const BoardSpec& board, const CameraModel& camera,
                                      const Pose& T_camera_board, const RenderOptions& options,
                                      Rng& rng);

struct SyntheticOptions {
  std::uint64_t seed = 1;
  int views = 15;
  BoardSpec board = default_synthetic_board();
  CameraModel camera;  ///< true camera; default the D435 depth intrinsics, no distortion
  Pose T_flange_camera = default_T_flange_camera();       ///< true extrinsic
  Eigen::Vector3d board_center{0.5, 0.0, 0.0};            ///< on the table (z = 0)
  double board_yaw_deg = 0.0;                             ///< board x axis vs base x, about base z
  double min_distance = 0.25, max_distance = 0.35;        ///< camera to board centre (m)
  double min_elevation_deg = 30, max_elevation_deg = 80;  ///< stratified (golden-ratio sequence)
  double min_azimuth_deg = 60, max_azimuth_deg = 300;     ///< stratified; 180 = robot side
  double max_roll_deg = 60;                               ///< random roll about the optical axis
  double aim_jitter = 0.03;           ///< random offset of the look-at point (m)
  double min_visible_fraction = 0.8;  ///< of the corners, else resampled (chessboards: all)
  RenderOptions render;               ///< render.corner_noise_px is the "pixel noise"
  double pose_noise_mm = 0.0;         ///< per-axis noise on the recorded flange positions
  double pose_noise_deg =
      0.0;                   ///< per-axis noise (rotation vector) on the recorded flange rotations
  int corrupt = 0;           ///< frames whose recorded pose is replaced by a wrong one
  double corrupt_mm = 40.0;  ///< size of those errors (translation, random direction)
  double corrupt_deg = 6.0;  ///< (rotation, random axis)
  double intrinsics_error_px = 0.0;  ///< noise on fx, fy, cx, cy written to camera.yaml
  /// Optional kinematic check of a flange pose (e.g. Panda IK in the CLI); a view whose flange pose
  /// is rejected is resampled. Without it a flange pose is kept when it lies 0.25..0.8 m from the
  /// Panda's shoulder (0, 0, 0.333) and at least 5 cm above the table.
  std::function<bool(const Pose& T_base_flange)> reachable;
};

struct SyntheticGroundTruth {
  Pose T_flange_camera = Pose::Identity();
  Pose T_base_board = Pose::Identity();
  CameraModel camera;  ///< true intrinsics (camera.yaml may differ by intrinsics_error_px)
  std::vector<std::pair<std::string, Pose>> T_base_flange;  ///< true flange pose per frame
  std::vector<std::string> corrupted;                       ///< frames with a wrong recorded pose
  double pixel_noise = 0, pose_noise_mm = 0, pose_noise_deg = 0;
  std::uint64_t seed = 0;
};

/// Writes camera.yaml, board.yaml, poses.csv, images/<frame>.png and ground_truth.yaml into `dir`
/// (created if needed). Byte-identical output for the same options. Throws InfeasibleError when no
/// valid view can be sampled.
SyntheticGroundTruth generate_synthetic_recording(const SyntheticOptions& options,
                                                  const std::string& dir);

void write_ground_truth_yaml(const SyntheticGroundTruth& truth, const std::string& path);
/// Reads ground_truth.yaml (tests and reports only; the calibration itself never reads it).
SyntheticGroundTruth load_ground_truth_yaml(const std::string& path);

}  // namespace nbvgrasp::calib
