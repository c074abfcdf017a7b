#include "nbvgrasp/replay/recording.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iterator>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "json_util.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/npy.hpp"
#include "nbvgrasp/replay/image_codec.hpp"

namespace nbvgrasp::replay {

namespace fs = std::filesystem;
using nlohmann::json;

const char* to_string(PoseFrame frame) { return frame == PoseFrame::kCamera ? "camera" : "flange"; }

namespace {

constexpr const char* kFormat = "nbvgrasp-recording";
constexpr int kVersion = 1;
// Default TUM depth scale (their PNGs store 5000 units per metre) and the intrinsics TUM lists as
// the ROS default for its Kinect sequences, used when a sequence brings no camera_info.yaml.
constexpr double kTumDepthScale = 5000.0;

std::string resolve(const std::string& dir, const std::string& path) {
  if (path.empty()) return path;
  const fs::path p(path);
  return p.is_absolute() ? p.lexically_normal().string()
                         : (fs::path(dir) / p).lexically_normal().string();
}

std::string read_text(const std::string& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open " + what);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

bool safe_id(const std::string& id) {
  if (id.empty() || id == "." || id == "..") return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
  });
}

calib::CameraModel camera_from_json(const json& j, const std::string& where) {
  if (!j.is_object()) throw InputError(where + ": expected an object (ROS camera_info style)");
  detail::check_keys(j, where,
                     {"image_width", "image_height", "camera_matrix", "distortion_model",
                      "distortion_coefficients", "width", "height", "K", "D", "camera_name"});
  calib::CameraModel cam;
  // Both spellings: the OpenCV/ROS YAML file's and the sensor_msgs/CameraInfo message's.
  const bool message = j.contains("K");
  cam.intrinsics.width = detail::get_int(j, message ? "width" : "image_width", where);
  cam.intrinsics.height = detail::get_int(j, message ? "height" : "image_height", where);
  std::vector<double> k;
  if (message) {
    k = detail::get_numbers(j, "K", where);
  } else {
    if (!j.contains("camera_matrix")) throw InputError(where + ": missing field 'camera_matrix'");
    const json& km = j["camera_matrix"];
    k = km.is_object() ? detail::get_numbers(km, "data", where + ".camera_matrix")
                       : detail::get_numbers(j, "camera_matrix", where);
  }
  calib::set_camera_matrix(k, &cam.intrinsics, where, "camera_matrix");
  std::vector<double> d;
  const char* dkey = message ? "D" : "distortion_coefficients";
  if (j.contains(dkey)) {
    const json& dm = j[dkey];
    d = dm.is_object() ? detail::get_numbers(dm, "data", where + "." + dkey)
                       : detail::get_numbers(j, dkey, where);
  }
  if (d.size() > 5)
    throw InputError(where + ": at most 5 distortion coefficients (k1 k2 p1 p2 k3), got " +
                     std::to_string(d.size()));
  for (std::size_t i = 0; i < d.size(); ++i) cam.distortion[i] = d[i];
  return cam;
}

// The planner's camera model is an ideal pinhole: distorted images must be rectified first.
void require_pinhole(const calib::CameraModel& cam, const std::string& where) {
  if (cam.has_distortion())
    throw InputError(where +
                     ": non-zero distortion coefficients; the planner needs rectified depth "
                     "images (RealSense and Azure Kinect depth streams already are): rectify "
                     "them and write distortion_model: none");
}

planning::ViewCandidate candidate_from_json(const json& j, const std::string& where) {
  if (!j.is_object()) throw InputError(where + ": expected an object");
  detail::check_keys(j, where, {"index", "T_base_camera", "q", "azimuth", "elevation", "roll"});
  planning::ViewCandidate c;
  c.index = detail::get_int(j, "index", where);
  if (!j.contains("T_base_camera")) throw InputError(where + ": missing field 'T_base_camera'");
  c.T_world_camera = detail::pose_from_json(j["T_base_camera"], where + ".T_base_camera");
  if (j.contains("q")) {
    const auto q = detail::get_numbers(j, "q", where);
    if (q.size() != 7) throw InputError(where + ": field 'q' needs 7 joint angles");
    for (int i = 0; i < 7; ++i) c.q[i] = q[static_cast<std::size_t>(i)];
  }
  if (j.contains("azimuth")) c.azimuth = detail::get_number(j, "azimuth", where);
  if (j.contains("elevation")) c.elevation = detail::get_number(j, "elevation", where);
  if (j.contains("roll")) c.roll = detail::get_number(j, "roll", where);
  return c;
}

json candidate_to_json(const planning::ViewCandidate& c) {
  return {{"index", c.index},
          {"T_base_camera", detail::pose_to_json(c.T_world_camera)},
          {"q", std::vector<double>(c.q.data(), c.q.data() + 7)},
          {"azimuth", c.azimuth},
          {"elevation", c.elevation},
          {"roll", c.roll}};
}

// Splits a TUM text line into whitespace-separated fields; comments and blank lines give none.
std::vector<std::string> fields_of(const std::string& line) {
  std::vector<std::string> out;
  if (line.empty() || line[0] == '#') return out;
  std::istringstream is(line);
  std::string f;
  while (is >> f) out.push_back(f);
  return out;
}

double parse_number(const std::string& text, const std::string& where) {
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(v))
    throw InputError(where + ": '" + text + "' is not a finite number");
  return v;
}

template <class F>
void for_each_line(const std::string& path, const char* what, F f) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open " + what);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto fields = fields_of(line);
    if (!fields.empty()) f(fields, path + ":" + std::to_string(number));
  }
}

std::string first_existing(const std::string& dir, std::initializer_list<const char*> names) {
  for (const char* n : names)
    if (fs::is_regular_file(fs::path(dir) / n)) return (fs::path(dir) / n).string();
  return "";
}

}  // namespace

std::vector<double> pose_matrix(const Pose& pose) { return detail::pose_matrix(pose); }

Pose pose_from_matrix(const std::vector<double>& m, const std::string& what) {
  return detail::pose_from_matrix(m, what);
}

RecordingMeta parse_meta(const std::string& text, const std::string& source,
                         const std::string& dir) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw InputError(source + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw InputError(source + ": expected a JSON object");
  detail::check_keys(j, source,
                     {"format", "version", "target_class", "camera_info", "depth_scale", "config",
                      "candidates", "T_flange_camera", "T_base_recording", "given_box", "seed"});
  if (detail::get_string(j, "format", source) != kFormat)
    throw InputError(source + ": field 'format' must be \"" + kFormat + "\"");
  if (detail::get_int(j, "version", source) != kVersion)
    throw InputError(source + ": field 'version' = " + j["version"].dump() +
                     ", this build reads version " + std::to_string(kVersion));
  RecordingMeta m;
  if (j.contains("target_class")) m.target_class = detail::get_string(j, "target_class", source);
  if (!j.contains("camera_info"))
    throw InputError(source +
                     ": missing field 'camera_info' (a camera_info YAML file name or object)");
  if (j["camera_info"].is_string()) {
    m.camera = calib::load_camera_yaml(resolve(dir, j["camera_info"].get<std::string>()));
  } else {
    m.camera = camera_from_json(j["camera_info"], source + ": camera_info");
  }
  require_pinhole(m.camera, source + ": camera_info");
  m.has_camera = true;
  if (j.contains("depth_scale")) {
    m.depth_scale = detail::get_number(j, "depth_scale", source);
    if (!(m.depth_scale > 0))
      throw InputError(
          source + ": field 'depth_scale' must be positive (depth PNG units per metre, 1000 = mm)");
  }
  if (j.contains("config")) m.config_path = resolve(dir, detail::get_string(j, "config", source));
  if (j.contains("candidates")) {
    const json& c = j["candidates"];
    const std::string where = source + ": candidates";
    if (!c.is_object())
      throw InputError(where +
                       ": expected {\"source\": \"list\" | \"sample-ik\" | \"sample-all\"}");
    detail::check_keys(c, where, {"source", "views"});
    const std::string src = detail::get_string(c, "source", where);
    if (src == "list") {
      m.candidate_source = CandidateSource::kList;
      if (!c.contains("views") || !c["views"].is_array())
        throw InputError(where + ": source 'list' needs an array 'views'");
      std::set<int> seen;
      for (std::size_t i = 0; i < c["views"].size(); ++i) {
        m.candidates.push_back(
            candidate_from_json(c["views"][i], where + ".views[" + std::to_string(i) + "]"));
        if (!seen.insert(m.candidates.back().index).second)
          throw InputError(where + ".views[" + std::to_string(i) + "]: duplicate index " +
                           std::to_string(m.candidates.back().index));
      }
    } else if (src == "sample-ik" || src == "sample-all") {
      if (c.contains("views"))
        throw InputError(where + ": 'views' is only allowed with source 'list'");
      m.candidate_source =
          src == "sample-ik" ? CandidateSource::kSampleIk : CandidateSource::kSampleAll;
    } else {
      throw InputError(where + ": source '" + src +
                       "' is unknown (expected list, sample-ik or sample-all)");
    }
  }
  if (j.contains("T_flange_camera"))
    m.T_flange_camera = detail::pose_from_json(j["T_flange_camera"], source + ": T_flange_camera");
  if (j.contains("T_base_recording"))
    m.T_base_recording =
        detail::pose_from_json(j["T_base_recording"], source + ": T_base_recording");
  if (j.contains("given_box"))
    m.given_box = detail::box_from_json(j["given_box"], source + ": given_box");
  if (j.contains("seed")) {
    if (!j["seed"].is_number_unsigned())
      throw InputError(source + ": field 'seed' must be a non-negative integer");
    m.seed = j["seed"].get<std::uint64_t>();
  }
  return m;
}

RecordedFrame parse_frame_line(const std::string& line, const std::string& source,
                               const std::string& dir) {
  json j;
  try {
    j = json::parse(line);
  } catch (const json::exception& e) {
    throw InputError(source + ": not valid JSON: " + e.what());
  }
  if (!j.is_object()) throw InputError(source + ": expected a JSON object per line");
  detail::check_keys(j, source,
                     {"id", "tick", "timestamp", "depth", "rgb", "detections", "T_base_camera",
                      "T_base_flange", "q"});
  RecordedFrame f;
  f.id = detail::get_string(j, "id", source);
  if (!safe_id(f.id))
    throw InputError(source + ": field 'id' = '" + f.id +
                     "' (letters, digits, '_', '-', '.' only)");
  if (j.contains("tick")) {
    if (!j["tick"].is_boolean()) throw InputError(source + ": field 'tick' must be true or false");
    f.tick = j["tick"].get<bool>();
  }
  if (j.contains("timestamp")) f.timestamp = detail::get_number(j, "timestamp", source);
  f.depth_path = resolve(dir, detail::get_string(j, "depth", source));
  if (j.contains("rgb")) f.rgb_path = resolve(dir, detail::get_string(j, "rgb", source));
  if (j.contains("detections"))
    f.detections_path = resolve(dir, detail::get_string(j, "detections", source));
  const bool camera = j.contains("T_base_camera"), flange = j.contains("T_base_flange");
  if (camera == flange)
    throw InputError(source +
                     ": exactly one of 'T_base_camera' (camera pose) or 'T_base_flange' (flange "
                     "pose) is needed");
  f.pose_frame = camera ? PoseFrame::kCamera : PoseFrame::kFlange;
  if (j.contains("q")) {
    const auto q = detail::get_numbers(j, "q", source);
    if (q.size() != 7) throw InputError(source + ": field 'q' needs 7 joint positions (rad)");
    f.joints = planning::Joints(Eigen::Map<const planning::Joints>(q.data()));
  }
  f.pose = detail::pose_from_json(j[camera ? "T_base_camera" : "T_base_flange"],
                                  source + (camera ? ": T_base_camera" : ": T_base_flange"));
  return f;
}

Sequence load_recording(const std::string& dir) {
  Sequence s;
  s.dir = dir;
  s.layout = "nbvgrasp";
  const std::string meta_path = (fs::path(dir) / "meta.json").string();
  s.meta = parse_meta(read_text(meta_path, "recording meta file (meta.json)"), meta_path, dir);
  const std::string frames_path = (fs::path(dir) / "frames.jsonl").string();
  std::ifstream in(frames_path);
  if (!in)
    throw InputError(frames_path +
                     ": cannot open the frame list (frames.jsonl, one JSON object per frame)");
  std::string line;
  int number = 0;
  std::set<std::string> ids;
  while (std::getline(in, line)) {
    ++number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::string where = frames_path + ":" + std::to_string(number);
    RecordedFrame f = parse_frame_line(line, where, dir);
    if (!ids.insert(f.id).second) throw InputError(where + ": duplicate frame id '" + f.id + "'");
    if (!f.detections_path.empty() && f.detections_path == f.depth_path)
      throw InputError(where + ": 'detections' names the depth file");
    s.frames.push_back(std::move(f));
  }
  if (s.frames.empty()) throw InputError(frames_path + ": no frames");
  return s;
}

std::vector<TumImageEntry> read_tum_image_list(const std::string& path) {
  std::vector<TumImageEntry> out;
  for_each_line(path, "TUM image list",
                [&](const std::vector<std::string>& f, const std::string& where) {
                  if (f.size() != 2)
                    throw InputError(where + ": expected 'timestamp path', got " +
                                     std::to_string(f.size()) + " fields");
                  TumImageEntry e{parse_number(f[0], where + ": timestamp"), f[1]};
                  if (!out.empty() && !(e.timestamp > out.back().timestamp))
                    throw InputError(where + ": timestamps must increase");
                  out.push_back(std::move(e));
                });
  return out;
}

std::vector<TumPose> read_tum_trajectory(const std::string& path) {
  std::vector<TumPose> out;
  for_each_line(
      path, "TUM trajectory", [&](const std::vector<std::string>& f, const std::string& where) {
        if (f.size() != 8)
          throw InputError(where + ": expected 'timestamp tx ty tz qx qy qz qw', got " +
                           std::to_string(f.size()) + " fields");
        double v[8];
        for (int i = 0; i < 8; ++i)
          v[i] = parse_number(f[static_cast<std::size_t>(i)],
                              where + ": field " + std::to_string(i + 1));
        Eigen::Vector4d q(v[4], v[5], v[6], v[7]);
        // TUM writes 4 decimals, so |q| is off by up to ~1e-4; anything further is not a rotation.
        if (std::abs(q.norm() - 1.0) > 1e-3) {
          std::ostringstream os;
          os << where << ": quaternion (qx qy qz qw) has norm " << q.norm() << ", expected 1";
          throw InputError(os.str());
        }
        q.normalize();
        TumPose p{v[0], pose_from_xyz_quat(Eigen::Vector3d(v[1], v[2], v[3]), q, where)};
        if (!out.empty() && !(p.timestamp > out.back().timestamp))
          throw InputError(where + ": timestamps must increase");
        out.push_back(p);
      });
  return out;
}

std::vector<std::pair<TumImageEntry, TumImageEntry>> read_tum_associations(
    const std::string& path) {
  std::vector<std::pair<TumImageEntry, TumImageEntry>> out;
  for_each_line(path, "TUM associations file",
                [&](const std::vector<std::string>& f, const std::string& where) {
                  if (f.size() != 4)
                    throw InputError(where +
                                     ": expected 't_rgb rgb_path t_depth depth_path', got " +
                                     std::to_string(f.size()) + " fields");
                  TumImageEntry a{parse_number(f[0], where + ": timestamp"), f[1]};
                  TumImageEntry b{parse_number(f[2], where + ": timestamp"), f[3]};
                  const bool a_depth = a.path.find("depth") != std::string::npos;
                  const bool b_depth = b.path.find("depth") != std::string::npos;
                  if (a_depth == b_depth)
                    throw InputError(where +
                                     ": cannot tell the depth image from the colour image (exactly "
                                     "one path must contain 'depth')");
                  if (a_depth) std::swap(a, b);
                  if (!out.empty() && !(b.timestamp > out.back().second.timestamp))
                    throw InputError(where + ": depth timestamps must increase");
                  out.emplace_back(std::move(a), std::move(b));
                });
  return out;
}

std::optional<Pose> interpolate_trajectory(const std::vector<TumPose>& trajectory, double t,
                                           double max_gap) {
  if (trajectory.empty() || !std::isfinite(t) || t < trajectory.front().timestamp ||
      t > trajectory.back().timestamp)
    return std::nullopt;
  const auto hi = std::lower_bound(trajectory.begin(), trajectory.end(), t,
                                   [](const TumPose& p, double x) { return p.timestamp < x; });
  if (hi->timestamp == t) return hi->pose;
  const auto lo = hi - 1;
  if (hi->timestamp - lo->timestamp > max_gap) return std::nullopt;
  return interpolate(lo->pose, hi->pose, (t - lo->timestamp) / (hi->timestamp - lo->timestamp));
}

Sequence load_tum_sequence(const std::string& dir, const ReadOptions& options) {
  Sequence s;
  s.dir = dir;
  s.layout = "tum";
  s.meta.candidate_source = CandidateSource::kSampleAll;
  const std::string camera_path = first_existing(dir, {"camera_info.yaml", "camera.yaml"});
  if (!camera_path.empty()) {
    s.meta.camera = calib::load_camera_yaml(camera_path);
    require_pinhole(s.meta.camera, camera_path);
    s.meta.has_camera = true;
  } else {
    s.meta.camera.intrinsics = PinholeIntrinsics{640, 480, 525.0, 525.0, 319.5, 239.5};
    s.meta.has_camera = false;
    s.notes.push_back(
        "no camera_info.yaml: TUM's default intrinsics 640x480, fx = fy = 525, cx = 319.5, cy = "
        "239.5");
  }
  s.meta.depth_scale = kTumDepthScale;
  const std::string scale_path = first_existing(dir, {"depth_scale.txt"});
  if (!scale_path.empty()) {
    std::string text = read_text(scale_path, "depth scale file");
    text.erase(text.find_last_not_of(" \t\r\n") + 1);
    text.erase(0, text.find_first_not_of(" \t\r\n"));
    s.meta.depth_scale = parse_number(text, scale_path);
    if (!(s.meta.depth_scale > 0))
      throw InputError(scale_path + ": depth scale must be positive (units per metre)");
  }

  std::vector<std::pair<TumImageEntry, TumImageEntry>> pairs;  // (rgb, depth); rgb path may be ""
  const std::string assoc =
      first_existing(dir, {"associations.txt", "assoc.txt", "associate.txt", "associated.txt"});
  if (!assoc.empty()) {
    pairs = read_tum_associations(assoc);
  } else {
    const std::string depth_list = first_existing(dir, {"depth.txt"});
    if (depth_list.empty())
      throw InputError(dir +
                       ": neither a recording (meta.json) nor a TUM RGB-D sequence (depth.txt or "
                       "associations.txt)");
    const auto depth = read_tum_image_list(depth_list);
    std::vector<TumImageEntry> rgb;
    if (const std::string rgb_list = first_existing(dir, {"rgb.txt"}); !rgb_list.empty())
      rgb = read_tum_image_list(rgb_list);
    for (const auto& d : depth) {
      // associate.py's rule: the nearest colour stamp within 0.02 s.
      TumImageEntry best{0.0, ""};
      double best_dt = 0.02;
      for (const auto& r : rgb)
        if (std::abs(r.timestamp - d.timestamp) <= best_dt)
          best_dt = std::abs(r.timestamp - d.timestamp), best = r;
      pairs.emplace_back(best, d);
    }
  }
  const std::string traj_path = first_existing(dir, {"groundtruth.txt", "trajectory.txt"});
  if (traj_path.empty())
    throw InputError(dir +
                     ": TUM sequence without groundtruth.txt or trajectory.txt (timestamp tx ty tz "
                     "qx qy qz qw)");
  const auto trajectory = read_tum_trajectory(traj_path);
  const fs::path det_dir = fs::path(dir) / "detections";
  const bool with_detections = fs::is_directory(det_dir);
  double last_tick = -1e300;
  std::set<std::string> ids;
  for (const auto& [rgb, depth] : pairs) {
    const std::optional<Pose> pose =
        interpolate_trajectory(trajectory, depth.timestamp, options.tum_max_pose_gap);
    const std::string stem = fs::path(depth.path).stem().string();
    if (!pose) {
      s.notes.push_back("frame " + stem + " skipped: no trajectory pose within " +
                        std::to_string(options.tum_max_pose_gap) + " s of its stamp");
      continue;
    }
    RecordedFrame f;
    f.id = stem;
    if (!safe_id(f.id) || !ids.insert(f.id).second)
      throw InputError(dir + ": depth image '" + depth.path +
                       "' has an unusable or duplicate file name");
    f.timestamp = depth.timestamp;
    f.depth_path = resolve(dir, depth.path);
    f.rgb_path = resolve(dir, rgb.path);
    if (with_detections) f.detections_path = (det_dir / (stem + ".detections.json")).string();
    f.pose = *pose;
    f.pose_frame = options.tum_pose_frame;
    f.tick = options.tum_tick_period <= 0 ||
             depth.timestamp >= last_tick + options.tum_tick_period - 1e-9;
    if (f.tick) last_tick = depth.timestamp;
    s.frames.push_back(std::move(f));
  }
  if (s.frames.empty())
    throw InputError(dir + ": no frame of the TUM sequence has a trajectory pose");
  return s;
}

Sequence load_sequence(const std::string& dir, const ReadOptions& options) {
  if (!fs::is_directory(dir)) throw InputError(dir + ": not a folder");
  if (fs::is_regular_file(fs::path(dir) / "meta.json")) return load_recording(dir);
  return load_tum_sequence(dir, options);
}

DepthImage read_depth_image(const std::string& path, double depth_scale) {
  const std::string ext = fs::path(path).extension().string();
  if (ext == ".npy") {
    std::vector<std::size_t> shape;
    std::vector<float> data = read_npy<float>(path, &shape);
    if (shape.size() != 2 || shape[0] == 0 || shape[1] == 0 || shape[0] > 4096 || shape[1] > 4096)
      throw InputError(path +
                       ": expected a float32 depth array of shape (height, width) in metres");
    DepthImage d;
    d.height = static_cast<int>(shape[0]);
    d.width = static_cast<int>(shape[1]);
    d.data = std::move(data);
    return d;
  }
  if (ext == ".png") return read_depth_png(path, depth_scale);
  throw InputError(path + ": depth images must be .png (16-bit) or .npy (float32 metres)");
}

LoadedFrame load_frame(const Sequence& sequence, const RecordedFrame& frame,
                       const std::optional<Pose>& T_flange_camera) {
  LoadedFrame out;
  perception::Observation& obs = out.observation;
  const PinholeIntrinsics& K = sequence.meta.camera.intrinsics;
  obs.intrinsics = K;
  obs.depth = read_depth_image(frame.depth_path, sequence.meta.depth_scale);
  if (obs.depth.width != K.width || obs.depth.height != K.height)
    throw InputError(frame.depth_path + ": depth image is " + std::to_string(obs.depth.width) +
                     " x " + std::to_string(obs.depth.height) + ", the camera_info says " +
                     std::to_string(K.width) + " x " + std::to_string(K.height));
  if (!frame.rgb_path.empty()) {
    std::ifstream in(frame.rgb_path, std::ios::binary);
    if (!in) throw InputError(frame.rgb_path + ": cannot open colour image");
    const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                          std::istreambuf_iterator<char>());
    obs.rgb = decode_rgb_image(bytes, frame.rgb_path);
    // A colour stream of another resolution (not registered to depth) is kept out of the picture.
    if (obs.rgb.width != K.width || obs.rgb.height != K.height) obs.rgb = RgbImage();
  }
  if (!frame.detections_path.empty()) {
    out.detections = perception::read_detections_file(frame.detections_path, K.width, K.height);
    obs.frame_path = frame.detections_path.substr(
        0, frame.detections_path.size() - std::string(".detections.json").size());
  }
  Pose T = frame.pose;
  if (frame.pose_frame == PoseFrame::kFlange) {
    const std::optional<Pose>& hand_eye =
        T_flange_camera ? T_flange_camera : sequence.meta.T_flange_camera;
    if (!hand_eye)
      throw InputError("frame " + frame.id +
                       ": a flange pose needs the hand-eye calibration (--camera-calibration "
                       "calib.yaml or T_flange_camera in meta.json)");
    T = T * *hand_eye;
  }
  obs.T_world_camera = sequence.meta.T_base_recording * T;
  out.joints = frame.joints;
  return out;
}

RecordingWriter::RecordingWriter(std::string dir) : dir_(std::move(dir)) {
  std::error_code ec;
  fs::create_directories(fs::path(dir_) / "frames", ec);
  if (ec) throw InputError(dir_ + ": cannot create the recording folder: " + ec.message());
  // A new recording starts a new frame list (frames are appended one by one as they come).
  std::ofstream(fs::path(dir_) / "frames.jsonl", std::ios::trunc);
}

void RecordingWriter::write_meta(const RecordingMeta& meta, const Config& config) {
  calib::write_camera_yaml(meta.camera, (fs::path(dir_) / "camera_info.yaml").string());
  {
    std::ofstream c(fs::path(dir_) / "config.yaml");
    c << to_yaml(config);
    if (!c) throw InputError(dir_ + "/config.yaml: write failed");
  }
  nlohmann::ordered_json j;
  j["format"] = kFormat;
  j["version"] = kVersion;
  j["target_class"] = meta.target_class;
  j["camera_info"] = "camera_info.yaml";
  j["depth_scale"] = meta.depth_scale;
  j["config"] = "config.yaml";
  nlohmann::ordered_json c;
  if (meta.candidate_source == CandidateSource::kList) {
    c["source"] = "list";
    nlohmann::ordered_json views = nlohmann::ordered_json::array();
    for (const auto& v : meta.candidates)
      views.push_back(nlohmann::ordered_json(candidate_to_json(v)));
    c["views"] = views;
  } else {
    c["source"] = meta.candidate_source == CandidateSource::kSampleIk ? "sample-ik" : "sample-all";
  }
  j["candidates"] = c;
  if (meta.T_flange_camera) j["T_flange_camera"] = detail::pose_to_json(*meta.T_flange_camera);
  if (!meta.T_base_recording.isApprox(Pose::Identity(), 0.0))
    j["T_base_recording"] = detail::pose_to_json(meta.T_base_recording);
  if (meta.given_box) j["given_box"] = detail::box_to_json(*meta.given_box);
  j["seed"] = meta.seed;
  std::ofstream out(fs::path(dir_) / "meta.json");
  out << j.dump(2) << "\n";
  if (!out) throw InputError(dir_ + "/meta.json: write failed");
}

void RecordingWriter::write_frame(int index, const perception::Observation& obs,
                                  const std::vector<perception::Detection>& detections,
                                  bool is_tick, const std::optional<planning::Joints>& joints) {
  if (index < 0) throw InputError("RecordingWriter::write_frame: negative frame index");
  std::ostringstream id_stream;
  id_stream << std::setw(6) << std::setfill('0') << index;
  const std::string id = id_stream.str();
  const fs::path frames = fs::path(dir_) / "frames";
  const std::string depth_name = "frames/" + id + ".depth.npy";
  write_npy<float>(
      (fs::path(dir_) / depth_name).string(), obs.depth.data,
      {static_cast<std::size_t>(obs.depth.height), static_cast<std::size_t>(obs.depth.width)});
  nlohmann::ordered_json line;
  line["id"] = id;
  line["tick"] = is_tick;
  line["timestamp"] = index;
  line["depth"] = depth_name;
  if (!obs.rgb.empty()) {
    const std::string rgb_name = "frames/" + id + ".rgb.png";
    detail::write_bytes((fs::path(dir_) / rgb_name).string(), encode_rgb_png(obs.rgb));
    line["rgb"] = rgb_name;
  }
  nlohmann::ordered_json dets = json::array();
  for (std::size_t k = 0; k < detections.size(); ++k) {
    const std::string mask_name = id + ".mask" + std::to_string(k) + ".png";
    detail::write_bytes((frames / mask_name).string(), encode_mask_png(detections[k].mask));
    dets.push_back({{"class", detections[k].class_name},
                    {"confidence", detections[k].confidence},
                    {"mask", mask_name}});
  }
  {
    std::ofstream d(frames / (id + ".detections.json"));
    d << dets.dump() << "\n";
    if (!d) throw InputError((frames / (id + ".detections.json")).string() + ": write failed");
  }
  line["detections"] = "frames/" + id + ".detections.json";
  line["T_base_camera"] = detail::pose_to_json(obs.T_world_camera);
  if (joints) line["q"] = std::vector<double>(joints->data(), joints->data() + 7);
  // Appended and flushed per frame: a recording cut short keeps every frame written so far.
  std::ofstream out(fs::path(dir_) / "frames.jsonl", std::ios::app);
  out << line.dump() << "\n" << std::flush;
  if (!out) throw InputError(dir_ + "/frames.jsonl: write failed (disk full?)");
}

}  // namespace nbvgrasp::replay
