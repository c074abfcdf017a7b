#include "nbvgrasp/calib/recording.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "nbvgrasp/core/errors.hpp"
#include "yaml_util.hpp"

namespace nbvgrasp::calib {

namespace fs = std::filesystem;
using detail::as_double;
using detail::as_doubles;
using detail::as_int;
using detail::as_string;
using detail::require;

bool CameraModel::has_distortion() const {
  return std::any_of(distortion.begin(), distortion.end(), [](double d) { return d != 0.0; });
}

Eigen::Vector2d CameraModel::project(const Eigen::Vector3d& p) const {
  const double x = p.x() / p.z(), y = p.y() / p.z();
  const auto& d = distortion;
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
  const double xd = x * radial + 2.0 * d[2] * x * y + d[3] * (r2 + 2.0 * x * x);
  const double yd = y * radial + d[2] * (r2 + 2.0 * y * y) + 2.0 * d[3] * x * y;
  return {intrinsics.fx * xd + intrinsics.cx, intrinsics.fy * yd + intrinsics.cy};
}

Eigen::Vector2d CameraModel::undistort(const Eigen::Vector2d& pixel) const {
  const double xd = (pixel.x() - intrinsics.cx) / intrinsics.fx;
  const double yd = (pixel.y() - intrinsics.cy) / intrinsics.fy;
  if (!has_distortion()) return {xd, yd};
  const auto& d = distortion;
  double x = xd, y = yd;
  for (int it = 0; it < 20; ++it) {
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
    const double dx = 2.0 * d[2] * x * y + d[3] * (r2 + 2.0 * x * x);
    const double dy = d[2] * (r2 + 2.0 * y * y) + 2.0 * d[3] * x * y;
    x = (xd - dx) / radial;
    y = (yd - dy) / radial;
  }
  return {x, y};
}

const char* to_string(BoardType type) {
  return type == BoardType::kCharuco ? "charuco" : "chessboard";
}

void BoardSpec::validate(const std::string& what) const {
  if (squares_x < 3 || squares_y < 3 || squares_x > 100 || squares_y > 100)
    throw InputError(what + ": squares_x and squares_y must be in 3..100, got " +
                     std::to_string(squares_x) + " x " + std::to_string(squares_y));
  if (!(std::isfinite(square_size) && square_size > 0 && square_size < 1.0))
    throw InputError(what + ": square_size must be in (0, 1) m");
  if (type == BoardType::kCharuco) {
    if (!(std::isfinite(marker_size) && marker_size > 0 && marker_size < square_size))
      throw InputError(what + ": marker_size must be positive and smaller than square_size");
    if (dictionary.empty()) throw InputError(what + ": dictionary is empty (e.g. DICT_5X5_100)");
  } else if (squares_x == squares_y) {
    // A square inner-corner grid has a 90 degree ordering ambiguity that no check can resolve.
    throw InputError(what + ": a chessboard needs squares_x != squares_y (got " +
                     std::to_string(squares_x) + " x " + std::to_string(squares_y) + ")");
  }
}

Eigen::Vector3d BoardSpec::corner_position(int id) const {
  const int nx = squares_x - 1;
  const int i = id % nx, j = id / nx;
  return {(i + 1) * square_size, (j + 1) * square_size, 0.0};
}

void set_camera_matrix(const std::vector<double>& k, PinholeIntrinsics* K, const std::string& where,
                       const std::string& field) {
  if (k.size() != 9) throw InputError(where + ": " + field + " needs 9 numbers (row-major 3x3)");
  if (k[1] != 0.0 || k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0)
    throw InputError(where + ": camera_matrix must be [fx, 0, cx, 0, fy, cy, 0, 0, 1] (no skew)");
  K->fx = k[0];
  K->cx = k[2];
  K->fy = k[4];
  K->cy = k[5];
  try {
    K->validate();
  } catch (const InputError& e) {
    throw InputError(where + ": " + e.what());
  }
}

CameraModel load_camera_yaml(const std::string& path) {
  const YAML::Node root = detail::load_yaml_file(path);
  CameraModel cam;
  cam.intrinsics.width = as_int(require(root, "image_width", path), "image_width", path);
  cam.intrinsics.height = as_int(require(root, "image_height", path), "image_height", path);
  const YAML::Node km = require(root, "camera_matrix", path);
  const YAML::Node kdata = km.IsMap() ? require(km, "data", path) : km;
  const auto k = as_doubles(kdata, "camera_matrix.data", path);
  set_camera_matrix(k, &cam.intrinsics, path, "camera_matrix.data");
  const std::string model =
      as_string(require(root, "distortion_model", path), "distortion_model", path);
  const YAML::Node dm = require(root, "distortion_coefficients", path);
  const YAML::Node ddata = dm.IsMap() ? require(dm, "data", path) : dm;
  const auto d = as_doubles(ddata, "distortion_coefficients.data", path);
  if (model == "plumb_bob") {
    if (d.size() != 0 && d.size() != 4 && d.size() != 5)
      throw InputError(
          path +
          ": plumb_bob distortion_coefficients need 4 or 5 numbers (k1 k2 p1 p2 [k3]), got " +
          std::to_string(d.size()));
  } else if (model == "none") {
    if (std::any_of(d.begin(), d.end(), [](double v) { return v != 0.0; }))
      throw InputError(path + ": distortion_model 'none' with non-zero distortion_coefficients");
  } else {
    throw InputError(path + ": distortion_model '" + model +
                     "' is not supported (expected plumb_bob or none)");
  }
  for (std::size_t i = 0; i < d.size() && i < 5; ++i) {
    if (!std::isfinite(d[i])) throw InputError(path + ": distortion_coefficients must be finite");
    cam.distortion[i] = d[i];
  }
  return cam;
}

void write_camera_yaml(const CameraModel& cam, const std::string& path) {
  YAML::Emitter out;
  const auto& k = cam.intrinsics;
  out << YAML::BeginMap;
  out << YAML::Key << "image_width" << YAML::Value << k.width;
  out << YAML::Key << "image_height" << YAML::Value << k.height;
  out << YAML::Key << "camera_name" << YAML::Value << "camera";
  out << YAML::Key << "camera_matrix" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "rows" << YAML::Value << 3 << YAML::Key << "cols" << YAML::Value << 3;
  out << YAML::Key << "data" << YAML::Value;
  detail::emit_doubles(out, {k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0});
  out << YAML::EndMap;
  out << YAML::Key << "distortion_model" << YAML::Value << "plumb_bob";
  out << YAML::Key << "distortion_coefficients" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "rows" << YAML::Value << 1 << YAML::Key << "cols" << YAML::Value << 5;
  out << YAML::Key << "data" << YAML::Value;
  detail::emit_doubles(out, std::vector<double>(cam.distortion.begin(), cam.distortion.end()));
  out << YAML::EndMap << YAML::EndMap;
  detail::write_text_file(path, std::string(out.c_str()) + "\n");
}

BoardSpec load_board_yaml(const std::string& path) {
  const YAML::Node root = detail::load_yaml_file(path);
  BoardSpec b;
  const std::string type = as_string(require(root, "type", path), "type", path);
  if (type == "charuco")
    b.type = BoardType::kCharuco;
  else if (type == "chessboard")
    b.type = BoardType::kChessboard;
  else
    throw InputError(path + ": type '" + type +
                     "' is not supported (expected charuco or chessboard)");
  b.squares_x = as_int(require(root, "squares_x", path), "squares_x", path);
  b.squares_y = as_int(require(root, "squares_y", path), "squares_y", path);
  b.square_size = as_double(require(root, "square_size", path), "square_size", path);
  if (b.type == BoardType::kCharuco) {
    b.marker_size = as_double(require(root, "marker_size", path), "marker_size", path);
    b.dictionary = as_string(require(root, "dictionary", path), "dictionary", path);
  } else {
    b.marker_size = 0.0;
    b.dictionary.clear();
  }
  b.validate(path);
  return b;
}

void write_board_yaml(const BoardSpec& b, const std::string& path) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "type" << YAML::Value << to_string(b.type);
  out << YAML::Key << "squares_x" << YAML::Value << b.squares_x;
  out << YAML::Key << "squares_y" << YAML::Value << b.squares_y;
  out << YAML::Key << "square_size" << YAML::Value;
  detail::emit_double(out, b.square_size);
  if (b.type == BoardType::kCharuco) {
    out << YAML::Key << "marker_size" << YAML::Value;
    detail::emit_double(out, b.marker_size);
    out << YAML::Key << "dictionary" << YAML::Value << b.dictionary;
  }
  out << YAML::EndMap;
  detail::write_text_file(path, std::string(out.c_str()) + "\n");
}

namespace {

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  const auto b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(trim(item));
  if (!line.empty() && line.back() == ',') out.push_back("");
  return out;
}

bool safe_frame_id(const std::string& id) {
  if (id.empty() || id == "." || id == "..") return false;
  return std::all_of(id.begin(), id.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
  });
}

}  // namespace

std::vector<std::pair<std::string, Pose>> load_poses_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  std::string line;
  int line_no = 0;
  bool header_seen = false;
  std::vector<std::pair<std::string, Pose>> poses;
  std::set<std::string> seen;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string t = trim(line);
    if (t.empty() || t[0] == '#') continue;
    const std::string where = path + ":" + std::to_string(line_no);
    const auto fields = split_csv(t);
    if (!header_seen) {
      const std::vector<std::string> expected = {"frame", "x", "y", "z", "qx", "qy", "qz", "qw"};
      if (fields != expected)
        throw InputError(where + ": expected the header 'frame,x,y,z,qx,qy,qz,qw'");
      header_seen = true;
      continue;
    }
    if (fields.size() != 8)
      throw InputError(where +
                       ": expected 8 comma-separated fields (frame,x,y,z,qx,qy,qz,qw), got " +
                       std::to_string(fields.size()));
    const std::string& id = fields[0];
    if (!safe_frame_id(id))
      throw InputError(where + ": frame id '" + id + "' must be letters, digits, '_', '-' or '.'");
    if (!seen.insert(id).second) throw InputError(where + ": duplicate frame id '" + id + "'");
    double v[7];
    for (int i = 0; i < 7; ++i) {
      try {
        std::size_t used = 0;
        v[i] = std::stod(fields[i + 1], &used);
        if (used != fields[i + 1].size()) throw std::invalid_argument("");
      } catch (const std::exception&) {
        throw InputError(where + ": '" + fields[i + 1] + "' is not a number");
      }
    }
    poses.emplace_back(
        id, pose_from_xyz_quat(Eigen::Vector3d(v[0], v[1], v[2]),
                               Eigen::Vector4d(v[3], v[4], v[5], v[6]), where + ": frame " + id));
  }
  if (!header_seen)
    throw InputError(path + ": empty file (expected the header 'frame,x,y,z,qx,qy,qz,qw')");
  return poses;
}

void write_poses_csv(const std::vector<std::pair<std::string, Pose>>& poses,
                     const std::string& path) {
  std::ostringstream os;
  os << "frame,x,y,z,qx,qy,qz,qw\n";
  for (const auto& [id, T] : poses) {
    const Eigen::Vector3d p = T.translation();
    const Eigen::Vector4d q = quat_xyzw(T);
    os << id;
    for (double v : {p.x(), p.y(), p.z(), q[0], q[1], q[2], q[3]})
      os << "," << detail::format_double(v);
    os << "\n";
  }
  detail::write_text_file(path, os.str());
}

Recording load_recording(const std::string& dir) {
  if (!fs::is_directory(dir)) throw InputError(dir + ": recording folder not found");
  Recording rec;
  rec.dir = dir;
  const fs::path root(dir);
  for (const char* name : {"camera.yaml", "board.yaml", "poses.csv"})
    if (!fs::exists(root / name))
      throw InputError((root / name).string() +
                       ": missing (a recording needs camera.yaml, board.yaml, "
                       "poses.csv and images/)");
  rec.camera = load_camera_yaml((root / "camera.yaml").string());
  rec.board = load_board_yaml((root / "board.yaml").string());
  const auto poses = load_poses_csv((root / "poses.csv").string());
  const fs::path images = root / "images";
  if (!fs::is_directory(images)) throw InputError(images.string() + ": images folder not found");

  std::set<std::string> image_ids;
  for (const auto& entry : fs::directory_iterator(images)) {
    if (!entry.is_regular_file() || entry.path().extension() != ".png") continue;
    image_ids.insert(entry.path().stem().string());
  }
  std::set<std::string> pose_ids;
  for (const auto& [id, T] : poses) {
    pose_ids.insert(id);
    const fs::path image = images / (id + ".png");
    if (image_ids.count(id) == 0) {
      rec.skipped.push_back({id, "no image " + image.string()});
      continue;
    }
    rec.frames.push_back({id, T, image.string()});
  }
  for (const auto& id : image_ids)  // std::set: sorted, deterministic
    if (pose_ids.count(id) == 0) rec.skipped.push_back({id, "image without a pose in poses.csv"});
  if (rec.frames.empty())
    throw InputError(dir + ": no frame of poses.csv has an image images/<frame>.png (" +
                     std::to_string(poses.size()) + " poses, " + std::to_string(image_ids.size()) +
                     " images)");
  return rec;
}

}  // namespace nbvgrasp::calib
