#include "nbvgrasp/calib/calibration_io.hpp"

#include <cmath>

#include "nbvgrasp/core/errors.hpp"
#include "yaml_util.hpp"

namespace nbvgrasp::calib {

namespace {

using detail::emit_double;
using detail::emit_doubles;

void emit_camera(YAML::Emitter& out, const CameraModel& cam) {
  const auto& k = cam.intrinsics;
  out << YAML::BeginMap;
  out << YAML::Key << "image_width" << YAML::Value << k.width;
  out << YAML::Key << "image_height" << YAML::Value << k.height;
  out << YAML::Key << "camera_matrix" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "rows" << YAML::Value << 3 << YAML::Key << "cols" << YAML::Value << 3;
  out << YAML::Key << "data" << YAML::Value;
  emit_doubles(out, {k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0});
  out << YAML::EndMap;
  out << YAML::Key << "distortion_model" << YAML::Value << "plumb_bob";
  out << YAML::Key << "distortion_coefficients" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "rows" << YAML::Value << 1 << YAML::Key << "cols" << YAML::Value << 5;
  out << YAML::Key << "data" << YAML::Value;
  emit_doubles(out, std::vector<double>(cam.distortion.begin(), cam.distortion.end()));
  out << YAML::EndMap << YAML::EndMap;
}

CameraModel read_camera(const YAML::Node& node, const std::string& file) {
  using namespace detail;
  CameraModel cam;
  cam.intrinsics.width = as_int(require(node, "image_width", file), "camera.image_width", file);
  cam.intrinsics.height = as_int(require(node, "image_height", file), "camera.image_height", file);
  const auto k = as_doubles(require(require(node, "camera_matrix", file), "data", file),
                            "camera.camera_matrix.data", file);
  if (k.size() != 9) throw InputError(file + ": camera.camera_matrix.data needs 9 numbers");
  cam.intrinsics.fx = k[0];
  cam.intrinsics.cx = k[2];
  cam.intrinsics.fy = k[4];
  cam.intrinsics.cy = k[5];
  try {
    cam.intrinsics.validate();
  } catch (const InputError& e) {
    throw InputError(file + ": camera: " + e.what());
  }
  const auto d = as_doubles(require(require(node, "distortion_coefficients", file), "data", file),
                            "camera.distortion_coefficients.data", file);
  if (d.size() > 5)
    throw InputError(file + ": camera.distortion_coefficients.data has more than 5 numbers");
  for (std::size_t i = 0; i < d.size(); ++i) cam.distortion[i] = d[i];
  return cam;
}

void emit_estimate(YAML::Emitter& out, const HandEyeEstimate& e) {
  out << YAML::BeginMap;
  out << YAML::Key << "method" << YAML::Value << to_string(e.method);
  out << YAML::Key << "rms_px" << YAML::Value;
  emit_double(out, e.rms_px);
  out << YAML::Key << "T_flange_camera" << YAML::Value << YAML::BeginMap;
  detail::emit_pose(out, e.T_flange_camera);
  out << YAML::EndMap;
  out << YAML::Key << "T_base_board" << YAML::Value << YAML::BeginMap;
  detail::emit_pose(out, e.T_base_board);
  out << YAML::EndMap << YAML::EndMap;
}

}  // namespace

void write_calibration_yaml(const CalibrationResult& r, const std::string& path,
                            const std::string& recording) {
  YAML::Emitter out;
  out << YAML::Comment(
      "nbvgrasp hand-eye calibration (docs/CALIBRATION.md). Frames: T_flange_camera maps "
      "camera (OpenCV optical) coordinates into the flange (panda_link8) frame.");
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << "nbvgrasp-camera-calibration-1";
  out << YAML::Key << "recording" << YAML::Value << recording;
  out << YAML::Key << "T_flange_camera" << YAML::Value << YAML::BeginMap;
  detail::emit_pose(out, r.T_flange_camera);
  out << YAML::Key << "stddev_position_m" << YAML::Value;
  emit_doubles(out, {r.stddev(0), r.stddev(1), r.stddev(2)});
  out << YAML::Key << "stddev_rotation_deg" << YAML::Value;
  emit_doubles(out, {rad_to_deg(r.stddev(3)), rad_to_deg(r.stddev(4)), rad_to_deg(r.stddev(5))});
  out << YAML::Key << "covariance" << YAML::Value
      << YAML::Comment("6x6, (tx, ty, tz [m], rx, ry, rz [rad]) in the flange frame");
  out << YAML::BeginSeq;
  for (int i = 0; i < 6; ++i) {
    std::vector<double> row(6);
    for (int j = 0; j < 6; ++j) row[j] = r.covariance(i, j);
    emit_doubles(out, row);
  }
  out << YAML::EndSeq << YAML::EndMap;
  out << YAML::Key << "T_base_board" << YAML::Value << YAML::BeginMap;
  detail::emit_pose(out, r.T_base_board);
  out << YAML::EndMap;
  out << YAML::Key << "intrinsics_refined" << YAML::Value << r.intrinsics_refined;
  out << YAML::Key << "camera" << YAML::Value;
  emit_camera(out, r.camera);

  out << YAML::Key << "residuals" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "rms_px" << YAML::Value;
  emit_double(out, r.rms_px);
  out << YAML::Key << "median_frame_rms_px" << YAML::Value;
  emit_double(out, r.median_frame_rms_px);
  out << YAML::Key << "max_frame_rms_px" << YAML::Value;
  emit_double(out, r.max_frame_rms_px);
  out << YAML::Key << "outlier_threshold_px" << YAML::Value;
  emit_double(out, r.outlier_threshold_px);
  out << YAML::Key << "corners_used" << YAML::Value << r.corners_used;
  out << YAML::Key << "frames" << YAML::Value << YAML::BeginSeq;
  for (const auto& f : r.frames) {
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "frame" << YAML::Value << YAML::DoubleQuoted
        << f.frame << YAML::Key << "corners" << YAML::Value << f.corners << YAML::Key << "rms_px"
        << YAML::Value;
    emit_double(out, f.rms_px);
    out << YAML::Key << "outlier" << YAML::Value << f.outlier << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;

  out << YAML::Key << "outliers" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& f : r.outliers) out << YAML::DoubleQuoted << f;
  out << YAML::EndSeq;
  out << YAML::Key << "skipped" << YAML::Value << YAML::BeginSeq;
  for (const auto& s : r.skipped)
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "frame" << YAML::Value << YAML::DoubleQuoted
        << s.frame << YAML::Key << "reason" << YAML::Value << YAML::DoubleQuoted << s.reason
        << YAML::EndMap;
  out << YAML::EndSeq;

  out << YAML::Key << "initial" << YAML::Value;
  emit_estimate(out, r.initial);
  out << YAML::Key << "closed_form_methods" << YAML::Value << YAML::BeginSeq;
  for (const auto& e : r.methods) emit_estimate(out, e);
  out << YAML::EndSeq;
  out << YAML::Key << "solver" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "rounds" << YAML::Value << r.rounds;
  out << YAML::Key << "iterations" << YAML::Value << r.iterations;
  out << YAML::Key << "seconds" << YAML::Value;
  emit_double(out, r.solve_seconds);
  out << YAML::Key << "detect_seconds" << YAML::Value;
  emit_double(out, r.detect_seconds);
  out << YAML::EndMap;
  out << YAML::EndMap;
  if (!out.good()) throw InputError(path + ": YAML emitter error: " + out.GetLastError());
  detail::write_text_file(path, std::string(out.c_str()) + "\n");
}

CameraCalibration load_camera_calibration(const std::string& path) {
  using namespace detail;
  const YAML::Node root = load_yaml_file(path);
  if (!root.IsMap())
    throw InputError(path + ": expected a calibration file written by `nbvgrasp calibrate`");
  const std::string format = as_string(require(root, "format", path), "format", path);
  if (format != "nbvgrasp-camera-calibration-1")
    throw InputError(path + ": field 'format' is '" + format +
                     "', expected nbvgrasp-camera-calibration-1");
  CameraCalibration c;
  const YAML::Node x = require(root, "T_flange_camera", path);
  c.T_flange_camera = read_pose(x, "T_flange_camera", path);
  c.T_base_board = read_pose(require(root, "T_base_board", path), "T_base_board", path);
  if (const YAML::Node sp = x["stddev_position_m"]) {
    const auto v = as_doubles(sp, "T_flange_camera.stddev_position_m", path);
    if (v.size() != 3)
      throw InputError(path + ": T_flange_camera.stddev_position_m needs 3 numbers");
    for (int i = 0; i < 3; ++i) c.stddev(i) = v[i];
  }
  if (const YAML::Node sr = x["stddev_rotation_deg"]) {
    const auto v = as_doubles(sr, "T_flange_camera.stddev_rotation_deg", path);
    if (v.size() != 3)
      throw InputError(path + ": T_flange_camera.stddev_rotation_deg needs 3 numbers");
    for (int i = 0; i < 3; ++i) c.stddev(3 + i) = deg_to_rad(v[i]);
  }
  const YAML::Node refined = require(root, "intrinsics_refined", path);
  bool is_refined = false;
  try {
    is_refined = refined.as<bool>();
  } catch (const YAML::Exception&) {
    throw InputError(path + ": field 'intrinsics_refined' must be true or false");
  }
  if (is_refined) c.camera = read_camera(require(root, "camera", path), path);
  if (const YAML::Node res = root["residuals"]) {
    // yaml-cpp throws BadSubscript when a scalar is indexed by a key.
    if (!res.IsMap()) throw InputError(path + ": field 'residuals' must be a map");
    if (const YAML::Node rms = res["rms_px"]) c.rms_px = as_double(rms, "residuals.rms_px", path);
  }
  return c;
}

}  // namespace nbvgrasp::calib
