// Tests of the calib module: recording format, board detection, synthetic recordings, hand-eye
// calibration with Ceres refinement and outliers, the calibration file, and the CLI.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>
#include <opencv2/imgcodecs.hpp>

#include "cli_runner.hpp"
#include "nbvgrasp/calib/board_detection.hpp"
#include "nbvgrasp/calib/calibration_io.hpp"
#include "nbvgrasp/calib/hand_eye.hpp"
#include "nbvgrasp/calib/recording.hpp"
#include "nbvgrasp/calib/synthetic.hpp"
#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::calib {
namespace {

namespace fs = std::filesystem;

// ctest runs every test in its own process: synthetic recordings are cached on disk, keyed by the
// test binary's build time so that a rebuilt generator never hands out stale recordings.
fs::path cache_root() {
  const auto stamp = fs::last_write_time("/proc/self/exe").time_since_epoch().count();
  return fs::path(NBVGRASP_CALIB_TEST_CACHE) / std::to_string(stamp);
}

fs::path scratch_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       ("nbvgrasp_calib_test_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

/// Generates (once, atomically) and returns the folder of a named synthetic recording.
std::string recording(const std::string& name, const SyntheticOptions& options) {
  const fs::path dir = cache_root() / name;
  if (fs::exists(dir / "ground_truth.yaml")) return dir.string();
  const fs::path tmp = cache_root() / (name + ".tmp" + std::to_string(::getpid()));
  fs::remove_all(tmp);
  generate_synthetic_recording(options, tmp.string());
  std::error_code ec;
  fs::rename(tmp, dir, ec);  // fails harmlessly when a parallel test got there first
  if (ec) fs::remove_all(tmp);
  return dir.string();
}

SyntheticOptions clean_options() {
  SyntheticOptions o;  // 15 views, 0.5 px corner noise
  o.seed = 1;
  return o;
}

std::string clean_recording() { return recording("clean", clean_options()); }

std::string corrupted_recording() {
  SyntheticOptions o = clean_options();
  o.corrupt = 2;
  return recording("corrupt2", o);
}

double error_mm(const Pose& a, const Pose& b) { return translation_distance(a, b) * 1e3; }
double error_deg(const Pose& a, const Pose& b) { return rad_to_deg(rotation_distance(a, b)); }

Pose true_flange(const SyntheticGroundTruth& gt, const std::string& frame) {
  for (const auto& [id, T] : gt.T_base_flange)
    if (id == frame) return T;
  ADD_FAILURE() << "no ground truth for frame " << frame;
  return Pose::Identity();
}

void copy_recording(const std::string& from, const fs::path& to) {
  fs::copy(from, to, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

// ---------------------------------------------------------------- recording format

TEST(CalibRecording, CameraYamlRoundTrips) {
  const fs::path dir = scratch_dir("camera");
  CameraModel cam;
  cam.intrinsics.fx = 600.25;
  cam.intrinsics.fy = 601.5;
  cam.intrinsics.cx = 321.125;
  cam.intrinsics.cy = 239.75;
  cam.distortion = {0.1, -0.05, 0.001, -0.002, 0.01};
  write_camera_yaml(cam, (dir / "camera.yaml").string());
  const CameraModel back = load_camera_yaml((dir / "camera.yaml").string());
  EXPECT_EQ(back.intrinsics.width, 640);
  EXPECT_EQ(back.intrinsics.fx, cam.intrinsics.fx);
  EXPECT_EQ(back.intrinsics.cy, cam.intrinsics.cy);
  EXPECT_EQ(back.distortion, cam.distortion);
  fs::remove_all(dir);
}

TEST(CalibRecording, DistortionModelProjectsAndUndistortsConsistently) {
  CameraModel cam;
  cam.distortion = {-0.2, 0.05, 0.001, -0.001, 0.0};
  const Eigen::Vector3d p(0.12, -0.08, 0.4);
  const Eigen::Vector2d uv = cam.project(p);
  const Eigen::Vector2d n = cam.undistort(uv);
  EXPECT_NEAR(n.x(), p.x() / p.z(), 1e-9);
  EXPECT_NEAR(n.y(), p.y() / p.z(), 1e-9);
  EXPECT_GT((uv - CameraModel{}.project(p)).norm(), 1.0);  // the distortion does something
}

TEST(CalibRecording, CameraYamlErrorsNameTheField) {
  const fs::path dir = scratch_dir("camera_bad");
  std::ofstream(dir / "camera.yaml")
      << "image_width: 640\nimage_height: 480\n"
         "camera_matrix: {rows: 3, cols: 3, data: [1, 0, 2, 0, 1, 2, 0, 0, 1]}\n"
         "distortion_model: fisheye\ndistortion_coefficients: {data: [0, 0, 0, 0]}\n";
  EXPECT_NE(error_of([&] {
              load_camera_yaml((dir / "camera.yaml").string());
            }).find("distortion_model 'fisheye'"),
            std::string::npos);
  std::ofstream(dir / "camera2.yaml") << "image_width: 640\nimage_height: 480\n";
  EXPECT_NE(error_of([&] {
              load_camera_yaml((dir / "camera2.yaml").string());
            }).find("missing field 'camera_matrix'"),
            std::string::npos);
  fs::remove_all(dir);
}

TEST(CalibRecording, BoardYamlRoundTripsAndRejectsBadBoards) {
  const fs::path dir = scratch_dir("board");
  const BoardSpec b = default_synthetic_board();
  write_board_yaml(b, (dir / "board.yaml").string());
  const BoardSpec back = load_board_yaml((dir / "board.yaml").string());
  EXPECT_EQ(back.squares_x, b.squares_x);
  EXPECT_EQ(back.marker_size, b.marker_size);
  EXPECT_EQ(back.dictionary, b.dictionary);
  std::ofstream(dir / "bad.yaml")
      << "type: hexagon\nsquares_x: 5\nsquares_y: 4\nsquare_size: 0.03\n";
  EXPECT_NE(error_of([&] { load_board_yaml((dir / "bad.yaml").string()); }).find("type 'hexagon'"),
            std::string::npos);
  std::ofstream(dir / "square.yaml")
      << "type: chessboard\nsquares_x: 6\nsquares_y: 6\nsquare_size: 0.03\n";
  EXPECT_NE(error_of([&] {
              load_board_yaml((dir / "square.yaml").string());
            }).find("squares_x != squares_y"),
            std::string::npos);
  fs::remove_all(dir);
}

TEST(CalibRecording, BoardCornerNumberingFollowsOpenCv) {
  BoardSpec b;  // 10 x 7, 30 mm
  EXPECT_EQ(b.corner_count(), 54);
  EXPECT_TRUE(b.corner_position(0).isApprox(Eigen::Vector3d(0.03, 0.03, 0)));
  EXPECT_TRUE(b.corner_position(9).isApprox(Eigen::Vector3d(0.03, 0.06, 0)));
  EXPECT_TRUE(b.corner_position(53).isApprox(Eigen::Vector3d(0.27, 0.18, 0)));
}

TEST(CalibRecording, PosesCsvErrorsNameFileAndLine) {
  const fs::path dir = scratch_dir("poses");
  const std::string f = (dir / "poses.csv").string();
  std::ofstream(f) << "frame,x,y,z,qw,qx,qy,qz\n";
  EXPECT_NE(error_of([&] { load_poses_csv(f); }).find(":1: expected the header"),
            std::string::npos);
  std::ofstream(f) << "frame,x,y,z,qx,qy,qz,qw\n000,0,0,0,0,0,0,1\n001,0,0,abc,0,0,0,1\n";
  EXPECT_NE(error_of([&] { load_poses_csv(f); }).find(":3: 'abc' is not a number"),
            std::string::npos);
  std::ofstream(f) << "frame,x,y,z,qx,qy,qz,qw\n000,0,0,0,0,0,0,1\n000,0,0,0,0,0,0,1\n";
  EXPECT_NE(error_of([&] { load_poses_csv(f); }).find("duplicate frame id '000'"),
            std::string::npos);
  std::ofstream(f) << "frame,x,y,z,qx,qy,qz,qw\n000,0,0,0,0,0,0,2\n";
  EXPECT_NE(error_of([&] { load_poses_csv(f); }).find("unit quaternion"), std::string::npos);
  std::ofstream(f) << "frame,x,y,z,qx,qy,qz,qw\n../x,0,0,0,0,0,0,1\n";
  EXPECT_NE(error_of([&] { load_poses_csv(f); }).find("frame id '../x'"), std::string::npos);
  fs::remove_all(dir);
}

TEST(CalibRecording, PosesCsvRoundTripsExactly) {
  const fs::path dir = scratch_dir("poses_rt");
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.1 / 3, -0.2, 1.0 / 7);
  write_poses_csv({{"a", T}, {"b", Pose::Identity()}}, (dir / "poses.csv").string());
  const auto back = load_poses_csv((dir / "poses.csv").string());
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0].first, "a");
  EXPECT_EQ(back[0].second.translation(), T.translation());
  EXPECT_LT(rotation_distance(back[0].second, T), 1e-12);
  fs::remove_all(dir);
}

TEST(CalibRecording, MissingFilesAreClearErrors) {
  EXPECT_NE(error_of([] {
              load_recording("/nonexistent/rec");
            }).find("/nonexistent/rec: recording folder not found"),
            std::string::npos);
  const fs::path dir = scratch_dir("missing");
  copy_recording(clean_recording(), dir);
  fs::remove(dir / "board.yaml");
  EXPECT_NE(error_of([&] { load_recording(dir.string()); }).find("board.yaml: missing"),
            std::string::npos);
  copy_recording(clean_recording(), dir);
  fs::remove_all(dir / "images");
  EXPECT_NE(error_of([&] { load_recording(dir.string()); }).find("images folder not found"),
            std::string::npos);
  fs::remove_all(dir);
}

TEST(CalibRecording, InconsistentFrameIdsAreListedAsSkips) {
  const fs::path dir = scratch_dir("ids");
  copy_recording(clean_recording(), dir);
  fs::remove(dir / "images" / "004.png");  // a pose without an image
  fs::copy_file(dir / "images" / "005.png",
                dir / "images" / "extra.png");  // an image without a pose
  const Recording rec = load_recording(dir.string());
  EXPECT_EQ(rec.frames.size(), 14u);
  ASSERT_EQ(rec.skipped.size(), 2u);
  EXPECT_EQ(rec.skipped[0].frame, "004");
  EXPECT_NE(rec.skipped[0].reason.find("no image"), std::string::npos);
  EXPECT_EQ(rec.skipped[1].frame, "extra");
  EXPECT_NE(rec.skipped[1].reason.find("without a pose"), std::string::npos);
  const CalibrationResult r = calibrate(rec);  // the rest still calibrates
  EXPECT_EQ(r.skipped.size(), 2u);
  EXPECT_EQ(r.frames.size(), 14u);
  fs::remove_all(dir);
}

TEST(CalibRecording, NoCommonFrameIsAnError) {
  const fs::path dir = scratch_dir("nocommon");
  copy_recording(clean_recording(), dir);
  std::ofstream(dir / "poses.csv") << "frame,x,y,z,qx,qy,qz,qw\nzzz,0,0,0,0,0,0,1\n";
  EXPECT_NE(
      error_of([&] { load_recording(dir.string()); }).find("no frame of poses.csv has an image"),
      std::string::npos);
  fs::remove_all(dir);
}

// ---------------------------------------------------------------- detection and rendering

TEST(CalibDetection, ImageWithoutBoardIsSkippedWithReason) {
  const fs::path dir = scratch_dir("noboard");
  copy_recording(clean_recording(), dir);
  const cv::Mat grey(480, 640, CV_8UC1, cv::Scalar(128));
  ASSERT_TRUE(cv::imwrite((dir / "images" / "003.png").string(), grey));
  std::ofstream(dir / "images" / "007.png") << "not a png";
  const Recording rec = load_recording(dir.string());
  const DetectionReport det = detect_recording(rec);
  EXPECT_EQ(det.observations.size(), 13u);
  ASSERT_EQ(det.skipped.size(), 2u);
  EXPECT_EQ(det.skipped[0].frame, "003");
  EXPECT_NE(det.skipped[0].reason.find("board not found"), std::string::npos);
  EXPECT_EQ(det.skipped[1].frame, "007");
  EXPECT_NE(det.skipped[1].reason.find("cannot read image"), std::string::npos);
  fs::remove_all(dir);
}

TEST(CalibDetection, WrongImageSizeIsSkipped) {
  const fs::path dir = scratch_dir("size");
  copy_recording(clean_recording(), dir);
  ASSERT_TRUE(cv::imwrite((dir / "images" / "002.png").string(),
                          cv::Mat(240, 320, CV_8UC1, cv::Scalar(0))));
  const DetectionReport det = detect_recording(load_recording(dir.string()));
  ASSERT_EQ(det.skipped.size(), 1u);
  EXPECT_NE(det.skipped[0].reason.find("image is 320x240, camera.yaml says 640x480"),
            std::string::npos);
  fs::remove_all(dir);
}

TEST(CalibDetection, NoiselessCornersAreUnbiasedAndSubpixel) {
  // Guards both the renderer's pixel convention and the workaround for OpenCV 4.6's +0.5 px shift
  // of ChArUco corners.
  const BoardSpec board = default_synthetic_board();
  CameraModel cam;
  RenderOptions ro;
  ro.corner_noise_px = 0.0;
  ro.intensity_noise = 0.0;
  Rng rng = make_rng(5, "test");
  double sx = 0, sy = 0, s2 = 0;
  int n = 0;
  // Board face up on a table (its z axis points down), centred at the origin.
  Pose T_table_board = Pose::Identity();
  T_table_board.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  T_table_board.translation() = -T_table_board.linear() * Eigen::Vector3d(0.14, 0.1, 0);
  for (int k = 0; k < 3; ++k) {
    const Pose T_table_camera = hemisphere_view(
        Eigen::Vector3d::Zero(), 0.3, deg_to_rad(120.0 * k + 20), deg_to_rad(60.0 + 8 * k));
    const Pose T_camera_board = T_table_camera.inverse() * T_table_board;
    const Image<std::uint8_t> img = render_board_view(board, cam, T_camera_board, ro, rng);
    const BoardDetection det = detect_board(img, board);
    ASSERT_GT(det.ids.size(), 60u) << "view " << k;
    for (std::size_t i = 0; i < det.ids.size(); ++i) {
      const Eigen::Vector2d e =
          det.image_points[i] - cam.project(T_camera_board * board.corner_position(det.ids[i]));
      sx += e.x(), sy += e.y(), s2 += e.squaredNorm(), ++n;
    }
  }
  EXPECT_LT(std::abs(sx / n), 0.03);
  EXPECT_LT(std::abs(sy / n), 0.03);
  EXPECT_LT(std::sqrt(s2 / n), 0.1);
}

TEST(CalibDetection, RealisedCornerNoiseMatchesTheRequestedPixelNoise) {
  const std::string dir = clean_recording();
  const SyntheticGroundTruth gt = load_ground_truth_yaml(dir + "/ground_truth.yaml");
  const DetectionReport det = detect_recording(load_recording(dir));
  ASSERT_EQ(det.observations.size(), 15u);
  double sum = 0;
  int n = 0;
  for (const auto& f : det.observations) {
    const Pose T_camera_board =
        (true_flange(gt, f.frame) * gt.T_flange_camera).inverse() * gt.T_base_board;
    const auto proj = project_board_points(f.board_points, T_camera_board, gt.camera);
    for (std::size_t i = 0; i < proj.size(); ++i)
      sum += (f.image_points[i] - proj[i]).squaredNorm(), n += 2;
  }
  const double per_axis = std::sqrt(sum / n);
  EXPECT_GT(per_axis, 0.4);
  EXPECT_LT(per_axis, 0.6);
}

TEST(CalibSynthetic, SameSeedGivesIdenticalBytes) {
  SyntheticOptions o;
  o.views = 4;
  o.seed = 11;
  o.corrupt = 1;
  o.pose_noise_mm = 0.2;
  const fs::path a = scratch_dir("det_a"), b = scratch_dir("det_b"), c = scratch_dir("det_c");
  generate_synthetic_recording(o, a.string());
  generate_synthetic_recording(o, b.string());
  o.seed = 12;
  generate_synthetic_recording(o, c.string());
  for (const char* f : {"camera.yaml", "board.yaml", "poses.csv", "ground_truth.yaml",
                        "images/000.png", "images/003.png"})
    EXPECT_EQ(read_file(a / f), read_file(b / f)) << f;
  EXPECT_NE(read_file(a / "poses.csv"), read_file(c / "poses.csv"));
  EXPECT_NE(read_file(a / "images/000.png"), read_file(c / "images/000.png"));
  for (const auto& d : {a, b, c}) fs::remove_all(d);
}

TEST(CalibSynthetic, DefaultExtrinsicIsThePandaYamlMount) {
  const YAML::Node root =
      YAML::LoadFile(std::string(NBVGRASP_TEST_DATA_DIR) + "/robots/panda.yaml");
  auto rpy = [](const YAML::Node& n) {
    return (Eigen::AngleAxisd(n[2].as<double>(), Eigen::Vector3d::UnitZ()) *
            Eigen::AngleAxisd(n[1].as<double>(), Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(n[0].as<double>(), Eigen::Vector3d::UnitX()))
        .toRotationMatrix();
  };
  Pose flange_hand = Pose::Identity();
  flange_hand.linear() = rpy(root["hand"]["flange_to_hand_rpy"]);
  Pose hand_camera = Pose::Identity();
  hand_camera.linear() = rpy(root["camera"]["hand_to_camera_rpy"]);
  const YAML::Node xyz = root["camera"]["hand_to_camera_xyz"];
  hand_camera.translation() =
      Eigen::Vector3d(xyz[0].as<double>(), xyz[1].as<double>(), xyz[2].as<double>());
  const Pose expected = flange_hand * hand_camera;
  EXPECT_LT(error_mm(default_T_flange_camera(), expected), 1e-9);
  EXPECT_LT(error_deg(default_T_flange_camera(), expected), 1e-9);
}

TEST(CalibSynthetic, RecordedPosesCarryTheRequestedCorruption) {
  const std::string dir = corrupted_recording();
  const SyntheticGroundTruth gt = load_ground_truth_yaml(dir + "/ground_truth.yaml");
  ASSERT_EQ(gt.corrupted.size(), 2u);
  for (const auto& [id, T] : load_poses_csv(dir + "/poses.csv")) {
    const bool bad = std::count(gt.corrupted.begin(), gt.corrupted.end(), id) > 0;
    const double mm = error_mm(T, true_flange(gt, id));
    if (bad)
      EXPECT_NEAR(mm, 40.0, 1e-6) << id;
    else
      EXPECT_LT(mm, 1e-9) << id;
  }
}

// ---------------------------------------------------------------- hand-eye calibration

TEST(CalibHandEye, RefinementMeetsTheBoundsAndBeatsEveryClosedFormMethod) {
  const std::string dir = clean_recording();
  const SyntheticGroundTruth gt = load_ground_truth_yaml(dir + "/ground_truth.yaml");
  const CalibrationResult r = calibrate(load_recording(dir));
  const double mm = error_mm(r.T_flange_camera, gt.T_flange_camera);
  const double deg = error_deg(r.T_flange_camera, gt.T_flange_camera);
  EXPECT_LT(mm, 0.5);
  EXPECT_LT(deg, 0.05);
  EXPECT_TRUE(r.outliers.empty());
  ASSERT_EQ(r.methods.size(), 5u);
  double best_mm = 1e9, best_deg = 1e9;
  for (const auto& m : r.methods) {
    best_mm = std::min(best_mm, error_mm(m.T_flange_camera, gt.T_flange_camera));
    best_deg = std::min(best_deg, error_deg(m.T_flange_camera, gt.T_flange_camera));
  }
  EXPECT_LT(mm, best_mm);
  EXPECT_LT(deg, best_deg);
  EXPECT_NEAR(r.rms_px, 0.5 * std::sqrt(2.0), 0.1);  // 2-D residual of 0.5 px per axis
}

TEST(CalibHandEye, CorruptedFramesAreOutliersAndTheResultKeepsTheBounds) {
  const std::string dir = corrupted_recording();
  const SyntheticGroundTruth gt = load_ground_truth_yaml(dir + "/ground_truth.yaml");
  const CalibrationResult r = calibrate(load_recording(dir));
  EXPECT_EQ(r.outliers, gt.corrupted);
  EXPECT_GE(r.rounds, 2);
  EXPECT_LT(error_mm(r.T_flange_camera, gt.T_flange_camera), 0.5);
  EXPECT_LT(error_deg(r.T_flange_camera, gt.T_flange_camera), 0.05);
  for (const auto& f : r.frames) EXPECT_EQ(f.outlier, f.rms_px > r.outlier_threshold_px) << f.frame;
}

TEST(CalibHandEye, StandardDeviationsMatchTheActualError) {
  const std::string dir = clean_recording();
  const SyntheticGroundTruth gt = load_ground_truth_yaml(dir + "/ground_truth.yaml");
  const CalibrationResult r = calibrate(load_recording(dir));
  // Error in the flange frame, the frame of the covariance.
  const Eigen::Vector3d dt = r.T_flange_camera.translation() - gt.T_flange_camera.translation();
  const Eigen::AngleAxisd dr(r.T_flange_camera.linear() * gt.T_flange_camera.linear().transpose());
  const Eigen::Vector3d rv = dr.axis() * dr.angle();
  for (int k = 0; k < 3; ++k) {
    EXPECT_GT(r.stddev(k), 1e-6);
    EXPECT_LT(std::abs(dt(k)), 4.0 * r.stddev(k)) << "axis " << k;
    EXPECT_LT(std::abs(rv(k)), 4.0 * r.stddev(3 + k)) << "axis " << k;
  }
  // And the noise level is what the residuals say: not over- or under-confident by 3x.
  const double predicted = r.stddev.head<3>().norm(), actual = dt.norm();
  EXPECT_LT(actual, 3.0 * predicted);
}

TEST(CalibHandEye, RefineIntrinsicsRecoversAWrongCameraMatrix) {
  const fs::path dir = scratch_dir("intrinsics");
  copy_recording(clean_recording(), dir);
  CameraModel wrong = load_camera_yaml((dir / "camera.yaml").string());
  const CameraModel truth = wrong;
  wrong.intrinsics.fx += 6;
  wrong.intrinsics.fy -= 4;
  wrong.intrinsics.cx += 3;
  wrong.intrinsics.cy -= 3;
  write_camera_yaml(wrong, (dir / "camera.yaml").string());
  const Recording rec = load_recording(dir.string());
  const CalibrationResult fixed = calibrate(rec);
  CalibrationOptions o;
  o.refine_intrinsics = true;
  const CalibrationResult refined = calibrate(rec, o);
  EXPECT_TRUE(refined.intrinsics_refined);
  EXPECT_NEAR(refined.camera.intrinsics.fx, truth.intrinsics.fx, 1.0);
  EXPECT_NEAR(refined.camera.intrinsics.fy, truth.intrinsics.fy, 1.0);
  EXPECT_NEAR(refined.camera.intrinsics.cx, truth.intrinsics.cx, 1.0);
  EXPECT_NEAR(refined.camera.intrinsics.cy, truth.intrinsics.cy, 1.0);
  EXPECT_LT(refined.rms_px, fixed.rms_px);
  const SyntheticGroundTruth gt = load_ground_truth_yaml((dir / "ground_truth.yaml").string());
  EXPECT_LT(error_mm(refined.T_flange_camera, gt.T_flange_camera),
            error_mm(fixed.T_flange_camera, gt.T_flange_camera));
  fs::remove_all(dir);
}

TEST(CalibHandEye, ChessboardOrderingIsResolvedAcrossFrames) {
  SyntheticOptions o;
  o.seed = 3;
  o.views = 10;
  o.board.type = BoardType::kChessboard;
  const std::string dir = recording("chess", o);
  const SyntheticGroundTruth gt = load_ground_truth_yaml(dir + "/ground_truth.yaml");
  const CalibrationResult r = calibrate(load_recording(dir));
  EXPECT_TRUE(r.outliers.empty());
  EXPECT_EQ(r.frames.size(), 10u);
  EXPECT_LT(error_mm(r.T_flange_camera, gt.T_flange_camera), 0.5);
  EXPECT_LT(error_deg(r.T_flange_camera, gt.T_flange_camera), 0.1);
  // The board frame is the true one or the true one turned by 180 degrees about the board centre.
  const Eigen::Vector2d size = o.board.size();
  Pose turn = Pose::Identity();
  turn.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  turn.translation() = Eigen::Vector3d(size.x(), size.y(), 0);
  const double direct = error_mm(r.T_base_board, gt.T_base_board);
  const double turned = error_mm(r.T_base_board, gt.T_base_board * turn);
  EXPECT_LT(std::min(direct, turned), 1.0);
}

TEST(CalibHandEye, TooFewFramesIsInfeasible) {
  const DetectionReport det = detect_recording(load_recording(clean_recording()));
  const std::vector<FrameObservation> two(det.observations.begin(), det.observations.begin() + 2);
  EXPECT_THROW(calibrate(two, CameraModel{}), InfeasibleError);
  EXPECT_THROW(initial_hand_eye(two, CameraModel{}, HandEyeMethod::kPark), InfeasibleError);
}

TEST(CalibHandEye, MethodNamesParse) {
  for (HandEyeMethod m : all_hand_eye_methods()) EXPECT_EQ(parse_hand_eye_method(to_string(m)), m);
  EXPECT_THROW(parse_hand_eye_method("magic"), NotFoundError);
}

// ---------------------------------------------------------------- calibration file

TEST(CalibIo, CalibrationFileRoundTrips) {
  const fs::path dir = scratch_dir("io");
  CalibrationOptions o;
  o.refine_intrinsics = true;
  const CalibrationResult r = calibrate(load_recording(clean_recording()), o);
  write_calibration_yaml(r, (dir / "calib.yaml").string(), "rec");
  const CameraCalibration c = load_camera_calibration((dir / "calib.yaml").string());
  EXPECT_LT(error_mm(c.T_flange_camera, r.T_flange_camera), 1e-9);
  EXPECT_LT(error_deg(c.T_flange_camera, r.T_flange_camera), 1e-9);
  EXPECT_LT(error_mm(c.T_base_board, r.T_base_board), 1e-9);
  ASSERT_TRUE(c.camera.has_value());
  EXPECT_EQ(c.camera->intrinsics.fx, r.camera.intrinsics.fx);
  EXPECT_EQ(c.camera->distortion, r.camera.distortion);
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(c.stddev(k), r.stddev(k), 1e-12 + 1e-9 * r.stddev(k));
  EXPECT_EQ(c.rms_px, r.rms_px);

  const CalibrationResult plain = calibrate(load_recording(clean_recording()));
  write_calibration_yaml(plain, (dir / "plain.yaml").string());
  EXPECT_FALSE(load_camera_calibration((dir / "plain.yaml").string()).camera.has_value());
  fs::remove_all(dir);
}

TEST(CalibIo, LoaderRejectsBrokenFiles) {
  const fs::path dir = scratch_dir("io_bad");
  EXPECT_NE(
      error_of([&] { load_camera_calibration((dir / "none.yaml").string()); }).find("cannot open"),
      std::string::npos);
  std::ofstream(dir / "other.yaml") << "format: something-else\n";
  EXPECT_NE(error_of([&] {
              load_camera_calibration((dir / "other.yaml").string());
            }).find("field 'format'"),
            std::string::npos);
  std::ofstream(dir / "edited.yaml")
      << "format: nbvgrasp-camera-calibration-1\nT_flange_camera:\n  position: [0.1, 0, 0]\n"
         "  quaternion_xyzw: [0, 0, 0, 1]\n  matrix: [[1, 0, 0, 0.2], [0, 1, 0, 0], [0, 0, 1, 0], "
         "[0, 0, 0, 1]]\n"
         "T_base_board: {position: [0, 0, 0], quaternion_xyzw: [0, 0, 0, 1]}\nintrinsics_refined: "
         "false\n";
  EXPECT_NE(
      error_of([&] { load_camera_calibration((dir / "edited.yaml").string()); }).find("disagrees"),
      std::string::npos);
  std::ofstream(dir / "noq.yaml")
      << "format: nbvgrasp-camera-calibration-1\nT_flange_camera: {position: [0, 0, 0]}\n";
  EXPECT_NE(error_of([&] {
              load_camera_calibration((dir / "noq.yaml").string());
            }).find("missing field 'quaternion_xyzw'"),
            std::string::npos);
  fs::remove_all(dir);
}

// ---------------------------------------------------------------- shipped recording and CLI

TEST(CalibData, ShippedRecordingCalibratesToItsGroundTruth) {
  // The shipped sample also carries 0.1 mm / 0.01 deg of flange pose noise and one corrupted frame
  // (docs/CALIBRATION.md); pose noise is coherent over a frame's corners, so the bound here is the
  // documented translation bound and twice its rotation bound.
  const std::string dir = std::string(NBVGRASP_TEST_DATA_DIR) + "/calibration/panda_d435_synthetic";
  const SyntheticGroundTruth gt = load_ground_truth_yaml(dir + "/ground_truth.yaml");
  ASSERT_EQ(gt.corrupted.size(), 1u);
  const CalibrationResult r = calibrate(load_recording(dir));
  EXPECT_EQ(r.outliers, gt.corrupted);
  EXPECT_TRUE(r.skipped.empty());
  const double mm = error_mm(r.T_flange_camera, gt.T_flange_camera);
  const double deg = error_deg(r.T_flange_camera, gt.T_flange_camera);
  EXPECT_LT(mm, 0.5);
  EXPECT_LT(deg, 0.1);
  for (const auto& m : r.methods) {
    EXPECT_LT(mm, error_mm(m.T_flange_camera, gt.T_flange_camera)) << to_string(m.method);
    EXPECT_LT(deg, error_deg(m.T_flange_camera, gt.T_flange_camera)) << to_string(m.method);
  }
}

TEST(CalibCli, SynthThenCalibrateWritesALoadableFile) {
  const fs::path dir = scratch_dir("cli");
  const std::string rec = (dir / "rec").string(), out = (dir / "calib.yaml").string();
  test::CommandResult r =
      test::run_cli("calibrate synth --out " + rec + " --seed 4 --views 6 --corrupt 0");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = test::run_cli("--json calibrate " + rec + " --out " + out + " --method daniilidis");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("\"error_mm\""), std::string::npos) << r.output;
  const CameraCalibration c = load_camera_calibration(out);
  const SyntheticGroundTruth gt = load_ground_truth_yaml(rec + "/ground_truth.yaml");
  EXPECT_LT(error_mm(c.T_flange_camera, gt.T_flange_camera), 1.0);
  fs::remove_all(dir);
}

// `nbvgrasp calibrate` end to end on the recording shipped in data/calibration: the text report
// names the corrupted frame as the only outlier, and the written file loads and meets the bounds of
// the shipped-data test above.
TEST(CalibCli, ShippedRecordingCalibratesEndToEnd) {
  const std::string rec = std::string(NBVGRASP_TEST_DATA_DIR) + "/calibration/panda_d435_synthetic";
  const SyntheticGroundTruth gt = load_ground_truth_yaml(rec + "/ground_truth.yaml");
  ASSERT_EQ(gt.corrupted.size(), 1u);
  const fs::path dir = scratch_dir("shipped");
  const std::string out = (dir / "calib.yaml").string();
  const test::CommandResult r = test::run_cli("calibrate " + rec + " --out " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("14 used, 1 outlier(s) [" + gt.corrupted[0] + "], 0 skipped"),
            std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("wrote " + out), std::string::npos) << r.output;
  const CameraCalibration c = load_camera_calibration(out);
  EXPECT_LT(error_mm(c.T_flange_camera, gt.T_flange_camera), 0.5);
  EXPECT_LT(error_deg(c.T_flange_camera, gt.T_flange_camera), 0.1);
  EXPECT_GT(c.stddev.minCoeff(), 0.0);
  EXPECT_FALSE(c.camera.has_value());  // intrinsics were not refined
  fs::remove_all(dir);
}

// A frame whose image is missing and a frame whose image shows no board are listed as skips by the
// CLI, which still calibrates from the rest and exits 0.
TEST(CalibCli, MissingAndBoardlessImagesAreListedSkips) {
  const std::string shipped =
      std::string(NBVGRASP_TEST_DATA_DIR) + "/calibration/panda_d435_synthetic";
  const fs::path dir = scratch_dir("skips");
  const fs::path rec = dir / "rec";
  copy_recording(shipped, rec);
  fs::remove(rec / "images" / "000.png");
  cv::imwrite((rec / "images" / "001.png").string(), cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)));
  const test::CommandResult r =
      test::run_cli("calibrate " + rec.string() + " --out " + (dir / "calib.yaml").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find(", 2 skipped"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("skipped 000:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("skipped 001: board not found"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(dir / "calib.yaml"));
  fs::remove_all(dir);
}

TEST(CalibCli, BadInputIsAOneLineError) {
  test::CommandResult r = test::run_cli("calibrate /nonexistent/rec");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("nbvgrasp: error: /nonexistent/rec: recording folder not found"),
            std::string::npos)
      << r.output;
  r = test::run_cli("calibrate");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("give a recording folder"), std::string::npos) << r.output;
  r = test::run_cli("calibrate " + clean_recording() + " --method magic --out /dev/null");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("unknown hand-eye method 'magic'"), std::string::npos) << r.output;
  for (const char* help : {"calibrate --help", "calibrate synth --help"})
    EXPECT_EQ(test::run_cli(help).exit_code, 0);
}

}  // namespace
}  // namespace nbvgrasp::calib
