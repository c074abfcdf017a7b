#pragma once

// Board corner detection (OpenCV, private) and per-frame PnP.

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/calib/recording.hpp"
#include "nbvgrasp/core/image.hpp"

namespace nbvgrasp::calib {

/// Corners found in one image, in BoardSpec numbering.
struct BoardDetection {
  std::vector<int> ids;
  std::vector<Eigen::Vector2d> image_points;  ///< pixel coordinates, pixel centres at integers
  int markers = 0;                            ///< ArUco markers decoded (ChArUco only)
};

/// Detects the board in a greyscale image: ChArUco by OpenCV 4.6's detectMarkers +
/// interpolateCornersCharuco (sub-pixel), chessboard by findChessboardCorners + cornerSubPix. A
/// chessboard's corner order can start at either end (a 180 degree ambiguity): detect_recording
/// resolves it across frames. Returns no corners when the board is not found; throws InputError for
/// an unknown dictionary or a board with more markers than the dictionary holds.
BoardDetection detect_board(const Image<std::uint8_t>& gray, const BoardSpec& board);

/// Reads a PNG (or any format OpenCV reads) as 8-bit greyscale; InputError when unreadable.
Image<std::uint8_t> read_gray_image(const std::string& path);

/// One usable frame: detected corners with their board points and the PnP board pose.
struct FrameObservation {
  std::string frame;
  Pose T_base_flange;
  std::vector<int> ids;
  std::vector<Eigen::Vector2d> image_points;
  std::vector<Eigen::Vector3d> board_points;
  Pose T_camera_board;    ///< per-frame PnP (IPPE + Levenberg-Marquardt refinement)
  double pnp_rms_px = 0;  ///< reprojection RMS of that PnP
};

struct DetectionOptions {
  int min_corners = 8;          ///< frames with fewer corners are skipped
  double max_pnp_rms_px = 5.0;  ///< frames whose own PnP fits worse are skipped (bad detection)
};

struct DetectionReport {
  std::vector<FrameObservation> observations;
  std::vector<SkippedFrame> skipped;  ///< the recording's skips plus the frames rejected here
};

/// Detects the board in every frame of the recording, runs PnP and skips (with a reason) unreadable
/// images, images of the wrong size, frames with too few or collinear corners and frames with a bad
/// PnP fit. For chessboards, the corner order of each frame is chosen so that the camera's rotation
/// relative to the first frame has the same angle as the flange's (an invariant of the unknown
/// extrinsic), which makes every frame use the same board frame.
DetectionReport detect_recording(const Recording& recording, const DetectionOptions& options = {});

/// Reprojection of board points through T_camera_board and the camera model.
std::vector<Eigen::Vector2d> project_board_points(const std::vector<Eigen::Vector3d>& board_points,
                                                  const Pose& T_camera_board,
                                                  const CameraModel& camera);

}  // namespace nbvgrasp::calib
