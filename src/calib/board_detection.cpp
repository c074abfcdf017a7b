#include "nbvgrasp/calib/board_detection.hpp"

#include <algorithm>
#include <cmath>
#include <map>

#include <Eigen/Eigenvalues>

#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "nbvgrasp/core/errors.hpp"
#include "opencv_util.hpp"

namespace nbvgrasp::calib {

namespace {

const std::map<std::string, cv::aruco::PREDEFINED_DICTIONARY_NAME>& dictionary_names() {
  using namespace cv::aruco;
  static const std::map<std::string, PREDEFINED_DICTIONARY_NAME> names = {
      {"DICT_4X4_50", DICT_4X4_50},
      {"DICT_4X4_100", DICT_4X4_100},
      {"DICT_4X4_250", DICT_4X4_250},
      {"DICT_4X4_1000", DICT_4X4_1000},
      {"DICT_5X5_50", DICT_5X5_50},
      {"DICT_5X5_100", DICT_5X5_100},
      {"DICT_5X5_250", DICT_5X5_250},
      {"DICT_5X5_1000", DICT_5X5_1000},
      {"DICT_6X6_50", DICT_6X6_50},
      {"DICT_6X6_100", DICT_6X6_100},
      {"DICT_6X6_250", DICT_6X6_250},
      {"DICT_6X6_1000", DICT_6X6_1000},
      {"DICT_7X7_50", DICT_7X7_50},
      {"DICT_7X7_100", DICT_7X7_100},
      {"DICT_7X7_250", DICT_7X7_250},
      {"DICT_7X7_1000", DICT_7X7_1000},
      {"DICT_ARUCO_ORIGINAL", DICT_ARUCO_ORIGINAL},
      {"DICT_APRILTAG_16h5", DICT_APRILTAG_16h5},
      {"DICT_APRILTAG_25h9", DICT_APRILTAG_25h9},
      {"DICT_APRILTAG_36h10", DICT_APRILTAG_36h10},
      {"DICT_APRILTAG_36h11", DICT_APRILTAG_36h11}};
  return names;
}

cv::Mat wrap(const Image<std::uint8_t>& gray) {
  return cv::Mat(gray.height, gray.width, CV_8UC1, const_cast<std::uint8_t*>(gray.data.data()));
}

BoardDetection detect_charuco(const cv::Mat& img, const BoardSpec& board) {
  BoardDetection det;
  const cv::Ptr<cv::aruco::CharucoBoard> cb = detail::make_charuco_board(board);
  std::vector<std::vector<cv::Point2f>> marker_corners;
  std::vector<int> marker_ids;
  cv::aruco::detectMarkers(img, cb->dictionary, marker_corners, marker_ids);
  det.markers = static_cast<int>(marker_ids.size());
  if (marker_ids.empty()) return det;
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, img, cb, corners, ids);
  // OpenCV 4.6 returns ChArUco corners shifted by +0.5 px (it offsets the points around its own
  // cornerSubPix call; opencv/opencv#25539, fixed upstream much later). Refining again from those
  // points converges to the saddle point in OpenCV's own pixel-centre convention, whatever the
  // version. The window stays clear of the markers: half the distance to the nearest marker corner.
  for (auto& c : corners) {
    double nearest = 1e9;
    for (const auto& m : marker_corners)
      for (const auto& p : m)
        nearest = std::min(nearest, static_cast<double>(std::hypot(p.x - c.x, p.y - c.y)));
    const int half = std::clamp(static_cast<int>(0.5 * nearest), 2, 10);
    std::vector<cv::Point2f> one{c};
    cv::cornerSubPix(img, one, cv::Size(half, half), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
    c = one[0];
  }
  for (std::size_t i = 0; i < ids.size(); ++i) {
    det.ids.push_back(ids[i]);
    det.image_points.emplace_back(corners[i].x, corners[i].y);
  }
  return det;
}

BoardDetection detect_chessboard(const cv::Mat& img, const BoardSpec& board) {
  BoardDetection det;
  const cv::Size pattern(board.squares_x - 1, board.squares_y - 1);
  std::vector<cv::Point2f> corners;
  // The sector-based detector: sub-pixel corners, and bounded time where the classic
  // findChessboardCorners can spend many times longer on an image with a partly hidden board
  // (docs/PERFORMANCE.md, "Measurements behind the code").
  const bool found =
      cv::findChessboardCornersSB(img, pattern, corners, cv::CALIB_CB_NORMALIZE_IMAGE);
  if (!found || static_cast<int>(corners.size()) != board.corner_count()) return det;
  // Refine in OpenCV's pixel-centre convention, in a window well inside one square.
  double spacing = 1e9;
  for (int j = 0; j < pattern.height; ++j)
    for (int i = 0; i + 1 < pattern.width; ++i) {
      const cv::Point2f d = corners[j * pattern.width + i + 1] - corners[j * pattern.width + i];
      spacing = std::min(spacing, static_cast<double>(std::hypot(d.x, d.y)));
    }
  const int half = std::clamp(static_cast<int>(spacing * 0.4), 2, 11);
  cv::cornerSubPix(img, corners, cv::Size(half, half), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 100, 1e-4));
  for (std::size_t i = 0; i < corners.size(); ++i) {
    det.ids.push_back(static_cast<int>(i));
    det.image_points.emplace_back(corners[i].x, corners[i].y);
  }
  return det;
}

struct PnpResult {
  bool ok = false;
  Pose T_camera_board = Pose::Identity();
  double rms = 0;
};

PnpResult solve_pnp(const std::vector<Eigen::Vector3d>& board_points,
                    const std::vector<Eigen::Vector2d>& image_points, const CameraModel& camera) {
  PnpResult r;
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  for (const auto& p : board_points) obj.emplace_back(p.x(), p.y(), p.z());
  for (const auto& p : image_points) img.emplace_back(p.x(), p.y());
  const cv::Mat K = detail::camera_matrix(camera);
  const cv::Mat D = detail::distortion_vector(camera);
  cv::Mat rvec, tvec;
  try {
    if (!cv::solvePnP(obj, img, K, D, rvec, tvec, false, cv::SOLVEPNP_IPPE)) return r;
    cv::solvePnPRefineLM(obj, img, K, D, rvec, tvec);
  } catch (const cv::Exception&) {
    return r;
  }
  r.T_camera_board = detail::pose_from_rvec_tvec(rvec, tvec);
  if (!is_valid_pose(r.T_camera_board, 1e-6)) return r;
  // The printed side faces the camera: the board's z axis (into the board) points away from it.
  if (r.T_camera_board.linear().col(2).dot(r.T_camera_board.translation()) <= 0) return r;
  const auto proj = project_board_points(board_points, r.T_camera_board, camera);
  double sum = 0;
  for (std::size_t i = 0; i < proj.size(); ++i) sum += (proj[i] - image_points[i]).squaredNorm();
  r.rms = std::sqrt(sum / std::max<std::size_t>(1, proj.size()));
  r.ok = true;
  return r;
}

/// Smallest spread of the board points across their principal axes, in units of squares.
double point_spread(const std::vector<Eigen::Vector3d>& pts, double square) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : pts) mean += p.head<2>();
  mean /= static_cast<double>(pts.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& p : pts) cov += (p.head<2>() - mean) * (p.head<2>() - mean).transpose();
  cov /= static_cast<double>(pts.size());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
  return std::sqrt(std::max(0.0, es.eigenvalues()(0))) / square;
}

/// Corner-id permutations of a chessboard detection that keep its grid: as found, reversed (180
/// degrees about the board centre) and the two mirrors (which PnP rejects as seen from behind).
std::vector<std::vector<int>> chessboard_orderings(const BoardSpec& board) {
  const int nx = board.squares_x - 1, ny = board.squares_y - 1, n = nx * ny;
  std::vector<std::vector<int>> out(4, std::vector<int>(n));
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int id = j * nx + i;
      out[0][id] = id;
      out[1][id] = n - 1 - id;
      out[2][id] = j * nx + (nx - 1 - i);
      out[3][id] = (ny - 1 - j) * nx + i;
    }
  return out;
}

double rotation_angle(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle(); }

}  // namespace

namespace detail {

cv::Ptr<cv::aruco::Dictionary> dictionary(const std::string& name) {
  const auto& names = dictionary_names();
  const auto it = names.find(name);
  if (it == names.end()) {
    std::string known;
    for (const auto& [n, v] : names) known += (known.empty() ? "" : ", ") + n;
    throw InputError("unknown ArUco dictionary '" + name + "' (known: " + known + ")");
  }
  return cv::aruco::getPredefinedDictionary(it->second);
}

cv::Ptr<cv::aruco::CharucoBoard> make_charuco_board(const BoardSpec& board) {
  const cv::Ptr<cv::aruco::Dictionary> dict = dictionary(board.dictionary);
  const int markers = board.squares_x * board.squares_y / 2;
  if (markers > dict->bytesList.rows)
    throw InputError("board: " + std::to_string(board.squares_x) + " x " +
                     std::to_string(board.squares_y) + " ChArUco squares need " +
                     std::to_string(markers) + " markers but " + board.dictionary + " has " +
                     std::to_string(dict->bytesList.rows));
  return cv::aruco::CharucoBoard::create(board.squares_x, board.squares_y,
                                         static_cast<float>(board.square_size),
                                         static_cast<float>(board.marker_size), dict);
}

cv::Mat camera_matrix(const CameraModel& camera) {
  cv::Mat K = (cv::Mat_<double>(3, 3) << camera.intrinsics.fx, 0, camera.intrinsics.cx, 0,
               camera.intrinsics.fy, camera.intrinsics.cy, 0, 0, 1);
  return K;
}

cv::Mat distortion_vector(const CameraModel& camera) {
  cv::Mat D(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) D.at<double>(0, i) = camera.distortion[i];
  return D;
}

Pose pose_from_rvec_tvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Pose T = Pose::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = R.at<double>(r, c);
    T.translation()(r) = tvec.at<double>(r);
  }
  return T;
}

}  // namespace detail

BoardDetection detect_board(const Image<std::uint8_t>& gray, const BoardSpec& board) {
  board.validate();
  if (gray.width <= 0 || gray.height <= 0 ||
      gray.data.size() != static_cast<std::size_t>(gray.width) * gray.height)
    throw InputError("detect_board: empty or inconsistent image");
  const cv::Mat img = wrap(gray);
  try {
    return board.type == BoardType::kCharuco ? detect_charuco(img, board)
                                             : detect_chessboard(img, board);
  } catch (const cv::Exception& e) {
    throw InputError(std::string("board detection failed in OpenCV: ") + e.what());
  }
}

Image<std::uint8_t> read_gray_image(const std::string& path) {
  cv::Mat m;
  try {
    m = cv::imread(path, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& e) {
    throw InputError(path + ": cannot read image: " + e.what());
  }
  if (m.empty()) throw InputError(path + ": cannot read image (missing or not an image)");
  Image<std::uint8_t> img(m.cols, m.rows);
  for (int v = 0; v < m.rows; ++v)
    std::copy(m.ptr<std::uint8_t>(v), m.ptr<std::uint8_t>(v) + m.cols, &img.at(0, v));
  return img;
}

std::vector<Eigen::Vector2d> project_board_points(const std::vector<Eigen::Vector3d>& board_points,
                                                  const Pose& T_camera_board,
                                                  const CameraModel& camera) {
  std::vector<Eigen::Vector2d> out;
  out.reserve(board_points.size());
  for (const auto& p : board_points) out.push_back(camera.project(T_camera_board * p));
  return out;
}

DetectionReport detect_recording(const Recording& rec, const DetectionOptions& options) {
  DetectionReport report;
  report.skipped = rec.skipped;
  const BoardSpec& board = rec.board;
  const auto orderings = board.type == BoardType::kChessboard ? chessboard_orderings(board)
                                                              : std::vector<std::vector<int>>{};
  const int min_corners = std::max(options.min_corners, 4);

  for (const RecordingFrame& frame : rec.frames) {
    auto skip = [&](const std::string& why) { report.skipped.push_back({frame.id, why}); };
    Image<std::uint8_t> gray;
    try {
      gray = read_gray_image(frame.image_path);
    } catch (const InputError& e) {
      skip(e.what());
      continue;
    }
    if (gray.width != rec.camera.intrinsics.width || gray.height != rec.camera.intrinsics.height) {
      skip("image is " + std::to_string(gray.width) + "x" + std::to_string(gray.height) +
           ", camera.yaml says " + std::to_string(rec.camera.intrinsics.width) + "x" +
           std::to_string(rec.camera.intrinsics.height));
      continue;
    }
    const BoardDetection det = detect_board(gray, board);
    if (static_cast<int>(det.ids.size()) < min_corners) {
      skip("board not found: " + std::to_string(det.ids.size()) + " corners (need " +
           std::to_string(min_corners) + ")");
      continue;
    }
    FrameObservation obs;
    obs.frame = frame.id;
    obs.T_base_flange = frame.T_base_flange;
    obs.image_points = det.image_points;

    if (board.type == BoardType::kCharuco) {
      obs.ids = det.ids;
      for (int id : obs.ids) obs.board_points.push_back(board.corner_position(id));
      if (point_spread(obs.board_points, board.square_size) < 0.5) {
        skip("corners are (nearly) collinear");
        continue;
      }
      const PnpResult pnp = solve_pnp(obs.board_points, obs.image_points, rec.camera);
      if (!pnp.ok) {
        skip("PnP failed");
        continue;
      }
      obs.T_camera_board = pnp.T_camera_board;
      obs.pnp_rms_px = pnp.rms;
    } else {
      // Try every grid-preserving ordering; keep the one consistent with the frames resolved so
      // far.
      double best_score = 1e18;
      bool any = false;
      for (const auto& order : orderings) {
        std::vector<int> ids;
        std::vector<Eigen::Vector3d> pts;
        for (int k : det.ids) {
          ids.push_back(order[k]);
          pts.push_back(board.corner_position(order[k]));
        }
        const PnpResult pnp = solve_pnp(pts, obs.image_points, rec.camera);
        if (!pnp.ok || pnp.rms > options.max_pnp_rms_px) continue;
        double score = 0;  // sum of rotation-angle mismatches against the resolved frames
        for (const FrameObservation& ref : report.observations) {
          const double flange =
              rotation_angle(obs.T_base_flange.linear().transpose() * ref.T_base_flange.linear());
          const double cam =
              rotation_angle(pnp.T_camera_board.linear() * ref.T_camera_board.linear().transpose());
          score += std::abs(flange - cam);
        }
        if (!any || score < best_score) {
          any = true;
          best_score = score;
          obs.ids = ids;
          obs.board_points = pts;
          obs.T_camera_board = pnp.T_camera_board;
          obs.pnp_rms_px = pnp.rms;
        }
      }
      if (!any) {
        skip("PnP failed for every corner ordering");
        continue;
      }
    }
    if (obs.pnp_rms_px > options.max_pnp_rms_px) {
      skip("bad board fit: PnP RMS " + std::to_string(obs.pnp_rms_px) + " px > " +
           std::to_string(options.max_pnp_rms_px));
      continue;
    }
    report.observations.push_back(std::move(obs));
  }
  return report;
}

}  // namespace nbvgrasp::calib
