#include "nbvgrasp/sim/scene.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::sim {
namespace {

using nlohmann::json;

constexpr const char* kFormat = "nbvgrasp-scene-1";

// Shortest decimal that parses back to the same double (at most 17 significant digits), so files
// are both exact and readable ("0.5", not "0.50000000000000000").
std::string format_number(double x) {
  if (x == 0.0) return std::signbit(x) ? "-0" : "0";
  char buf[40];
  for (int precision = 1; precision <= 17; ++precision) {
    std::snprintf(buf, sizeof(buf), "%.*g", precision, x);
    if (std::strtod(buf, nullptr) == x) break;
  }
  return buf;
}

std::string quote(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x",
                        static_cast<unsigned>(static_cast<unsigned char>(c)));
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

std::string number_list(std::initializer_list<double> values) {
  std::string out = "[";
  bool first = true;
  for (const double v : values) {
    out += (first ? "" : ", ") + format_number(v);
    first = false;
  }
  return out + "]";
}

void check_keys(const json& j, const std::set<std::string>& allowed, const std::string& where) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (allowed.count(it.key())) continue;
    std::string list;
    for (const auto& k : allowed) list += (list.empty() ? "" : ", ") + k;
    throw InputError(where + ": unknown field '" + it.key() + "' (allowed: " + list + ")");
  }
}

Eigen::VectorXd number_array(const json& j, std::size_t n, const std::string& where) {
  if (!j.is_array() || j.size() != n)
    throw InputError(where + ": expected a list of " + std::to_string(n) + " numbers");
  Eigen::VectorXd out(static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    // Bare NaN/Infinity tokens were turned into null by replace_non_finite_tokens.
    if (j[i].is_null())
      throw InputError(where + "[" + std::to_string(i) +
                       "]: NaN, Infinity or null is not a finite number");
    if (!j[i].is_number())
      throw InputError(where + "[" + std::to_string(i) + "]: expected a finite number, got " +
                       j[i].dump());
    const double x = j[i].get<double>();
    if (!std::isfinite(x))
      throw InputError(where + "[" + std::to_string(i) + "]: number is not finite");
    out[static_cast<Eigen::Index>(i)] = x;
  }
  return out;
}

Pose parse_pose_json(const json& j, const std::string& where) {
  if (!j.is_object())
    throw InputError(where +
                     ": expected {\"position\": [x, y, z], \"quaternion\": [qx, qy, qz, qw]}");
  check_keys(j, {"position", "quaternion"}, where);
  if (!j.contains("position")) throw InputError(where + ": missing field 'position'");
  if (!j.contains("quaternion")) throw InputError(where + ": missing field 'quaternion'");
  const Eigen::Vector3d p = number_array(j.at("position"), 3, where + ".position");
  const Eigen::Vector4d q = number_array(j.at("quaternion"), 4, where + ".quaternion");
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > kSceneQuaternionTolerance) {
    std::ostringstream os;
    os << where << ".quaternion: norm " << norm << " is not 1 (within " << kSceneQuaternionTolerance
       << "); give [qx, qy, qz, qw] of a unit quaternion";
    throw InputError(os.str());
  }
  const Eigen::Quaterniond quat = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized();
  Pose T = Pose::Identity();
  T.linear() = quat.toRotationMatrix();
  T.translation() = p;
  return T;
}

// JSON has no NaN or Infinity, but Python's json module writes them. Replace such bare tokens
// (outside strings) by null so that the error can name the field instead of a parser offset.
std::string replace_non_finite_tokens(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  bool in_string = false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      out += c;
      if (c == '\\' && i + 1 < text.size())
        out += text[++i];
      else if (c == '"')
        in_string = false;
      continue;
    }
    if (c == '"') {
      in_string = true;
      out += c;
      continue;
    }
    bool replaced = false;
    for (const char* token : {"-Infinity", "Infinity", "NaN", "-inf", "inf", "nan"}) {
      const std::size_t n = std::char_traits<char>::length(token);
      if (text.compare(i, n, token) == 0) {
        out += "null";
        i += n - 1;
        replaced = true;
        break;
      }
    }
    if (!replaced) out += c;
  }
  return out;
}

}  // namespace

void validate_scene(const Scene& scene, const ObjectCatalog& catalog, const std::string& source) {
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const SceneObject& o = scene.objects[i];
    const std::string where = source + ": objects[" + std::to_string(i) + "]";
    if (!catalog.contains(o.id)) {
      std::string known;
      for (const auto& id : catalog.ids()) known += (known.empty() ? "" : ", ") + id;
      throw InputError(where + ".id: unknown object id '" + o.id + "' (catalog " + catalog.path() +
                       " has: " + known + ")");
    }
    if (!is_valid_pose(o.T_world_object, 1e-6))
      throw InputError(where + ".pose: not a finite rigid transform");
    const TriangleMesh& mesh = catalog.render_mesh(o.id);
    double lowest = std::numeric_limits<double>::infinity();
    for (const auto& v : mesh.vertices) lowest = std::min(lowest, (o.T_world_object * v).z());
    if (lowest < -kSceneBelowTableTolerance) {
      std::ostringstream os;
      os << where << ".pose: object '" << o.id << "' reaches z = " << lowest
         << " m, below the table (z = 0) by more than " << kSceneBelowTableTolerance * 1000
         << " mm; raise position z by at least " << -lowest;
      throw InputError(os.str());
    }
  }
  const int n = static_cast<int>(scene.objects.size());
  if (scene.target_index < -1 || scene.target_index >= n)
    throw InputError(source + ": target_index: " + std::to_string(scene.target_index) +
                     " is out of range (-1 for none, or 0.." + std::to_string(n - 1) + ")");
  if (scene.target_index >= 0) {
    const std::string& cls =
        catalog.get(scene.objects[static_cast<std::size_t>(scene.target_index)].id).class_name;
    if (scene.target_class != cls)
      throw InputError(source + ": target_class: '" + scene.target_class +
                       "' does not match the class '" + cls + "' of objects[" +
                       std::to_string(scene.target_index) + "]");
  } else if (!scene.target_class.empty()) {
    throw InputError(source + ": target_class: '" + scene.target_class +
                     "' given but target_index is -1");
  }
  if (!(scene.occlusion == -1.0 || (scene.occlusion >= 0.0 && scene.occlusion <= 1.0)))
    throw InputError(source + ": occlusion: must be -1 (unknown) or in [0, 1]");
}

Scene scene_from_json(const std::string& text, const std::string& source,
                      const ObjectCatalog& catalog) {
  json root;
  try {
    // Scenes nest 5 levels deep; a bound keeps the recursive dump() of error messages off the stack
    // limit.
    constexpr int kMaxDepth = 64;
    root = json::parse(replace_non_finite_tokens(text), [&](int depth, json::parse_event_t, json&) {
      if (depth > kMaxDepth)
        throw InputError(source + ": JSON nested deeper than " + std::to_string(kMaxDepth) +
                         " levels");
      return true;
    });
  } catch (const json::exception& e) {
    // parse_error and out_of_range (a number such as 1e400 that overflows a double).
    throw InputError(source + ": invalid JSON: " + e.what());
  }
  if (!root.is_object())
    throw InputError(source + ": expected a JSON object with an 'objects' list");
  check_keys(root,
             {"format", "name", "seed", "target_index", "target_class", "occlusion", "objects"},
             source);
  if (root.contains("format")) {
    const json& f = root["format"];
    if (!f.is_string() || f.get<std::string>() != kFormat)
      throw InputError(source + ": format: expected \"" + std::string(kFormat) + "\", got " +
                       f.dump());
  }
  Scene scene;
  if (root.contains("name")) {
    if (!root["name"].is_string()) throw InputError(source + ": name: expected a string");
    scene.name = root["name"].get<std::string>();
  }
  if (root.contains("seed")) {
    if (!root["seed"].is_number_unsigned() &&
        !(root["seed"].is_number_integer() && root["seed"].get<long long>() >= 0))
      throw InputError(source + ": seed: expected a non-negative integer, got " +
                       root["seed"].dump());
    scene.seed = root["seed"].get<std::uint64_t>();
  }
  if (root.contains("target_index")) {
    if (!root["target_index"].is_number_integer())
      throw InputError(source + ": target_index: expected an integer, got " +
                       root["target_index"].dump());
    const long long t = root["target_index"].get<long long>();
    if (t < -1 || t > (1 << 30))
      throw InputError(source + ": target_index: " + std::to_string(t) +
                       " is out of range (-1 for none, or an object index)");
    scene.target_index = static_cast<int>(t);
  }
  if (root.contains("target_class")) {
    if (!root["target_class"].is_string())
      throw InputError(source + ": target_class: expected a string");
    scene.target_class = root["target_class"].get<std::string>();
  }
  if (root.contains("occlusion")) {
    if (!root["occlusion"].is_number())
      throw InputError(source + ": occlusion: expected a number, got " + root["occlusion"].dump());
    scene.occlusion = root["occlusion"].get<double>();
  }
  if (!root.contains("objects") || !root["objects"].is_array())
    throw InputError(source + ": objects: expected a list of {\"id\": ..., \"pose\": ...}");
  std::size_t i = 0;
  for (const json& o : root["objects"]) {
    const std::string where = source + ": objects[" + std::to_string(i++) + "]";
    if (!o.is_object()) throw InputError(where + ": expected {\"id\": ..., \"pose\": ...}");
    check_keys(o, {"id", "pose"}, where);
    if (!o.contains("id") || !o["id"].is_string())
      throw InputError(where + ".id: expected a catalog id string");
    if (!o.contains("pose")) throw InputError(where + ": missing field 'pose'");
    SceneObject so;
    so.id = o["id"].get<std::string>();
    so.T_world_object = parse_pose_json(o["pose"], where + ".pose");
    scene.objects.push_back(std::move(so));
  }
  // A hand-written scene may name the target by index only.
  if (scene.target_index >= 0 && scene.target_index < static_cast<int>(scene.objects.size()) &&
      scene.target_class.empty() &&
      catalog.contains(scene.objects[static_cast<std::size_t>(scene.target_index)].id))
    scene.target_class =
        catalog.get(scene.objects[static_cast<std::size_t>(scene.target_index)].id).class_name;
  validate_scene(scene, catalog, source);
  return scene;
}

Scene load_scene(const std::string& path, const ObjectCatalog& catalog) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open scene file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return scene_from_json(ss.str(), path, catalog);
}

std::string scene_to_json(const Scene& scene) {
  std::string out = "{\n";
  out += "  \"format\": " + quote(kFormat) + ",\n";
  out += "  \"name\": " + quote(scene.name) + ",\n";
  out += "  \"seed\": " + std::to_string(scene.seed) + ",\n";
  out += "  \"target_index\": " + std::to_string(scene.target_index) + ",\n";
  out += "  \"target_class\": " + quote(scene.target_class) + ",\n";
  out += "  \"occlusion\": " + format_number(scene.occlusion) + ",\n";
  out += "  \"objects\": [";
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const SceneObject& o = scene.objects[i];
    const Eigen::Vector3d p = o.T_world_object.translation();
    const Eigen::Vector4d q = quat_xyzw(o.T_world_object);
    out += i == 0 ? "\n" : ",\n";
    out += "    {\"id\": " + quote(o.id) +
           ", \"pose\": {\"position\": " + number_list({p.x(), p.y(), p.z()}) +
           ", \"quaternion\": " + number_list({q[0], q[1], q[2], q[3]}) + "}}";
  }
  out += scene.objects.empty() ? "]\n" : "\n  ]\n";
  out += "}\n";
  return out;
}

void save_scene(const std::string& path, const Scene& scene) {
  const std::string text = scene_to_json(scene);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw InputError(path + ": cannot open for writing");
  out << text;
  out.flush();
  if (!out) throw InputError(path + ": write failed");
}

VoxelBox ground_truth_target_box(const Scene& scene, const ObjectCatalog& catalog,
                                 const GridSpec& grid, const Pose& T_world_target) {
  if (scene.target_index < 0 || scene.target_index >= static_cast<int>(scene.objects.size()))
    throw InputError("scene " + scene.name + ": no target object");
  const SceneObject& target = scene.objects[static_cast<std::size_t>(scene.target_index)];
  const Aabb box = catalog.render_mesh(target.id).transformed(T_world_target).bounds();
  VoxelBox out;
  out.lo = grid.voxel_of(box.min).cwiseMax(VoxelIndex::Zero());
  out.hi = grid.voxel_of(box.max).cwiseMin(VoxelIndex::Constant(grid.resolution() - 1));
  return out;
}

VoxelBox ground_truth_target_box(const Scene& scene, const ObjectCatalog& catalog,
                                 const GridSpec& grid) {
  if (scene.target_index < 0 || scene.target_index >= static_cast<int>(scene.objects.size()))
    throw InputError("scene " + scene.name + ": no target object");
  return ground_truth_target_box(
      scene, catalog, grid,
      scene.objects[static_cast<std::size_t>(scene.target_index)].T_world_object);
}

}  // namespace nbvgrasp::sim
