// `nbvgrasp calibrate DIR` (hand-eye calibration of a recording) and `nbvgrasp calibrate synth`
// (synthetic recordings with ground truth). See docs/CALIBRATION.md.
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "nbvgrasp/calib/calibration_io.hpp"
#include "nbvgrasp/calib/hand_eye.hpp"
#include "nbvgrasp/calib/synthetic.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/robot/panda_model.hpp"

namespace nbvgrasp::cli {
namespace {

struct CalibrateOptions {
  std::string dir;
  std::string out = "calib.yaml";
  std::string method = "park";
  bool refine_intrinsics = false;
  int min_corners = 8;
  double outlier_factor = 3.0;
  double outlier_min_px = 2.0;
  double huber_px = 1.0;
  // synth
  std::string synth_out;
  std::uint64_t seed = 1;
  int views = 15;
  double pixel_noise = 0.5;
  double intensity_noise = 2.0;
  double blur = 0.7;
  double pose_noise_mm = 0.0;
  double pose_noise_deg = 0.0;
  int corrupt = 0;
  std::string board = "charuco";
  std::string true_extrinsic;
  double intrinsics_error_px = 0.0;
  bool no_ik = false;
};

std::string fixed(double v, int digits) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(digits) << v;
  return os.str();
}

nlohmann::json pose_json(const Pose& T) {
  const Eigen::Vector3d p = T.translation();
  const Eigen::Vector4d q = quat_xyzw(T);
  return {{"position", {p.x(), p.y(), p.z()}}, {"quaternion_xyzw", {q[0], q[1], q[2], q[3]}}};
}

void run_synth(const CalibrateOptions& o, const GlobalOptions& g) {
  calib::SyntheticOptions s;
  s.seed = o.seed;
  s.views = o.views;
  s.render.corner_noise_px = o.pixel_noise;
  s.render.intensity_noise = o.intensity_noise;
  s.render.blur_sigma = o.blur;
  s.pose_noise_mm = o.pose_noise_mm;
  s.pose_noise_deg = o.pose_noise_deg;
  s.corrupt = o.corrupt;
  s.intrinsics_error_px = o.intrinsics_error_px;
  if (o.board == "chessboard") {
    s.board.type = calib::BoardType::kChessboard;
    s.board.dictionary.clear();
  } else if (o.board != "charuco") {
    throw InputError("--board must be charuco or chessboard, got '" + o.board + "'");
  }
  // The Panda of the data directory: its camera mount is the default true extrinsic, and every
  // sampled flange pose must be reachable by its IK (within the joint limits).
  const robot::PandaModel panda(robot::load_robot_description(g.data_dir + "/robots/panda.yaml"));
  s.T_flange_camera = panda.description().T_flange_hand * panda.description().T_hand_camera;
  if (!o.true_extrinsic.empty())
    s.T_flange_camera = parse_pose(o.true_extrinsic, "--true-extrinsic");
  if (!o.no_ik) {
    s.reachable = [&panda](const Pose& T_base_flange) {
      robot::IkOptions ik;
      ik.max_attempts = 8;
      ik.limit_margin = 0.05;
      return panda.solve_ik(T_base_flange, robot::Frame::kFlange, panda.ready(), ik).has_value();
    };
  }
  if (!g.json) std::cerr << "rendering " << s.views << " views into " << o.synth_out << " ...\n";
  const calib::SyntheticGroundTruth truth = calib::generate_synthetic_recording(s, o.synth_out);
  if (g.json) {
    nlohmann::json j;
    j["recording"] = o.synth_out;
    j["views"] = s.views;
    j["seed"] = s.seed;
    j["corrupted"] = truth.corrupted;
    j["T_flange_camera"] = pose_json(truth.T_flange_camera);
    std::cout << j.dump() << "\n";
  } else {
    std::cout << "wrote " << s.views << " frames to " << o.synth_out << " (ground truth in "
              << (std::filesystem::path(o.synth_out) / "ground_truth.yaml").string() << ")\n";
  }
}

void run_calibrate(const CalibrateOptions& o, const GlobalOptions& g) {
  if (o.dir.empty())
    throw InputError(
        "calibrate: give a recording folder (nbvgrasp calibrate DIR) or use `calibrate synth`");
  calib::CalibrationOptions c;
  c.method = calib::parse_hand_eye_method(o.method);
  c.refine_intrinsics = o.refine_intrinsics;
  c.detection.min_corners = o.min_corners;
  c.outlier_factor = o.outlier_factor;
  c.outlier_min_px = o.outlier_min_px;
  c.huber_px = o.huber_px;
  const calib::Recording rec = calib::load_recording(o.dir);
  if (!g.json)
    std::cerr << "calibrating " << rec.frames.size() << " frames of " << o.dir << " ...\n";
  const calib::CalibrationResult r = calib::calibrate(rec, c);
  calib::write_calibration_yaml(r, o.out, o.dir);

  // Ground truth of synthetic recordings, for the report only.
  const std::filesystem::path gt_path = std::filesystem::path(o.dir) / "ground_truth.yaml";
  std::optional<calib::SyntheticGroundTruth> truth;
  if (std::filesystem::exists(gt_path)) truth = calib::load_ground_truth_yaml(gt_path.string());
  auto err_mm = [&](const Pose& X) {
    return translation_distance(X, truth->T_flange_camera) * 1e3;
  };
  auto err_deg = [&](const Pose& X) {
    return rad_to_deg(rotation_distance(X, truth->T_flange_camera));
  };

  if (g.json) {
    nlohmann::json j;
    j["calibration"] = o.out;
    j["T_flange_camera"] = pose_json(r.T_flange_camera);
    j["stddev_position_m"] = {r.stddev(0), r.stddev(1), r.stddev(2)};
    j["stddev_rotation_deg"] = {rad_to_deg(r.stddev(3)), rad_to_deg(r.stddev(4)),
                                rad_to_deg(r.stddev(5))};
    j["rms_px"] = r.rms_px;
    j["frames_used"] = r.frames.size() - r.outliers.size();
    j["outliers"] = r.outliers;
    j["skipped"] = nlohmann::json::array();
    for (const auto& s : r.skipped)
      j["skipped"].push_back({{"frame", s.frame}, {"reason", s.reason}});
    j["methods"] = nlohmann::json::array();
    for (const auto& m : r.methods) {
      nlohmann::json mj = {{"method", calib::to_string(m.method)}, {"rms_px", m.rms_px}};
      if (truth)
        mj["error_mm"] = err_mm(m.T_flange_camera), mj["error_deg"] = err_deg(m.T_flange_camera);
      j["methods"].push_back(mj);
    }
    if (truth)
      j["error_mm"] = err_mm(r.T_flange_camera), j["error_deg"] = err_deg(r.T_flange_camera);
    j["solve_seconds"] = r.solve_seconds;
    j["detect_seconds"] = r.detect_seconds;
    std::cout << j.dump() << "\n";
    return;
  }
  const Eigen::Vector3d p = r.T_flange_camera.translation();
  const Eigen::Vector4d q = quat_xyzw(r.T_flange_camera);
  std::cout << "frames: " << r.frames.size() - r.outliers.size() << " used, " << r.outliers.size()
            << " outlier(s)" << (r.outliers.empty() ? "" : " [");
  for (std::size_t i = 0; i < r.outliers.size(); ++i) std::cout << (i ? " " : "") << r.outliers[i];
  std::cout << (r.outliers.empty() ? "" : "]") << ", " << r.skipped.size() << " skipped\n";
  for (const auto& s : r.skipped) std::cout << "  skipped " << s.frame << ": " << s.reason << "\n";
  std::cout << "T_flange_camera: position " << fixed(p.x(), 5) << " " << fixed(p.y(), 5) << " "
            << fixed(p.z(), 5) << " m, quaternion xyzw " << fixed(q[0], 5) << " " << fixed(q[1], 5)
            << " " << fixed(q[2], 5) << " " << fixed(q[3], 5) << "\n";
  std::cout << "std dev: position " << fixed(r.stddev(0) * 1e3, 3) << " "
            << fixed(r.stddev(1) * 1e3, 3) << " " << fixed(r.stddev(2) * 1e3, 3) << " mm, rotation "
            << fixed(rad_to_deg(r.stddev(3)), 4) << " " << fixed(rad_to_deg(r.stddev(4)), 4) << " "
            << fixed(rad_to_deg(r.stddev(5)), 4) << " deg\n";
  std::cout << "reprojection RMS " << fixed(r.rms_px, 3) << " px over " << r.corners_used
            << " corners (outlier threshold " << fixed(r.outlier_threshold_px, 2) << " px), "
            << r.rounds << " round(s), " << r.iterations << " Ceres iterations, "
            << fixed(r.solve_seconds * 1e3, 1) << " ms\n";
  std::cout << "closed-form (cv::calibrateHandEye) on the same frames:\n";
  for (const auto& m : r.methods) {
    std::cout << "  " << std::left << std::setw(11) << calib::to_string(m.method) << std::right
              << " RMS " << fixed(m.rms_px, 3) << " px";
    if (truth)
      std::cout << ", error " << fixed(err_mm(m.T_flange_camera), 3) << " mm "
                << fixed(err_deg(m.T_flange_camera), 4) << " deg";
    std::cout << "\n";
  }
  if (truth)
    std::cout << "refined error vs ground_truth.yaml: " << fixed(err_mm(r.T_flange_camera), 3)
              << " mm " << fixed(err_deg(r.T_flange_camera), 4) << " deg\n";
  std::cout << "wrote " << o.out << "\n";
}

}  // namespace

void register_calibrate_command(CLI::App& app, const GlobalOptions& global) {
  auto o = std::make_shared<CalibrateOptions>();
  CLI::App* cal = app.add_subcommand(
      "calibrate", "Hand-eye calibration of a recording (or `calibrate synth` to make one)");
  cal->require_subcommand(0, 1);
  cal->add_option("dir", o->dir, "Recording folder: camera.yaml, board.yaml, poses.csv, images/");
  cal->add_option("--out", o->out, "Output calibration YAML")->capture_default_str();
  cal->add_option("--method", o->method,
                  "Initial hand-eye method: tsai, park, horaud, andreff, daniilidis")
      ->capture_default_str();
  cal->add_flag("--refine-intrinsics", o->refine_intrinsics, "Also refine fx, fy, cx, cy, k1, k2");
  cal->add_option("--min-corners", o->min_corners, "Frames with fewer corners are skipped")
      ->capture_default_str()
      ->check(CLI::Range(4, 10000));
  cal->add_option("--outlier-factor", o->outlier_factor,
                  "Outlier: frame RMS > max(factor * median, --outlier-min-px)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cal->add_option("--outlier-min-px", o->outlier_min_px, "Smallest outlier threshold (px)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cal->add_option("--huber", o->huber_px, "Huber loss scale (px)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  cal->callback([o, cal, &global] {
    if (cal->get_subcommands().empty()) run_calibrate(*o, global);
  });

  CLI::App* synth =
      cal->add_subcommand("synth", "Write a synthetic recording with known ground truth");
  synth->add_option("--out", o->synth_out, "Output folder")->required();
  synth->add_option("--seed", o->seed, "Random seed")->capture_default_str();
  synth->add_option("--views", o->views, "Number of frames")
      ->capture_default_str()
      ->check(CLI::Range(3, 1000));
  synth->add_option("--pixel-noise", o->pixel_noise, "Corner position noise (px, per axis)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  synth->add_option("--intensity-noise", o->intensity_noise, "Image grey-level noise (of 255)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  synth->add_option("--blur", o->blur, "Gaussian blur sigma (px)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  synth
      ->add_option("--pose-noise-mm", o->pose_noise_mm,
                   "Noise on recorded flange positions (mm, per axis)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  synth
      ->add_option("--pose-noise-deg", o->pose_noise_deg,
                   "Noise on recorded flange rotations (deg, per axis)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  synth->add_option("--corrupt", o->corrupt, "Frames whose recorded pose is wrong (4 cm, 6 deg)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  synth->add_option("--board", o->board, "charuco or chessboard")->capture_default_str();
  synth->add_option(
      "--true-extrinsic", o->true_extrinsic,
      "True T_flange_camera as x,y,z,qx,qy,qz,qw (default: data/robots/panda.yaml mount)");
  synth
      ->add_option("--intrinsics-error", o->intrinsics_error_px,
                   "Noise on fx, fy, cx, cy written to camera.yaml (px)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  synth->add_flag("--no-ik", o->no_ik,
                  "Skip the Panda IK reachability check of the sampled flange poses");
  synth->callback([o, &global] { run_synth(*o, global); });
}

}  // namespace nbvgrasp::cli
