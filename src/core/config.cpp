#include "nbvgrasp/core/config.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp {
namespace {

// One table of fields drives parsing, overriding, validation and printing, so that a key added here
// is known everywhere at once.
template <class Visitor>
void visit_fields(Config& c, Visitor&& v) {
  v.vec3("workspace", "origin", c.workspace.origin);
  v.real("workspace", "size", c.workspace.size, 1e-3, 10.0);

  v.integer("tsdf", "resolution", c.tsdf.resolution, 4, 512);
  v.real("tsdf", "truncation_voxels", c.tsdf.truncation_voxels, 1.0, 100.0);
  v.real("tsdf", "max_depth", c.tsdf.max_depth, 0.05, 100.0);

  v.integer("camera", "width", c.camera.intrinsics.width, 1, 8192);
  v.integer("camera", "height", c.camera.intrinsics.height, 1, 8192);
  v.real("camera", "fx", c.camera.intrinsics.fx, 1e-3, 1e5);
  v.real("camera", "fy", c.camera.intrinsics.fy, 1e-3, 1e5);
  v.real("camera", "cx", c.camera.intrinsics.cx, -1e5, 1e5);
  v.real("camera", "cy", c.camera.intrinsics.cy, -1e5, 1e5);
  v.real("camera", "near", c.camera.near, 1e-4, 100.0);
  v.real("camera", "far", c.camera.far, 1e-3, 1000.0);
  v.choice("camera", "depth_noise", c.camera.depth_noise, {"none", "dex", "stereo"});

  v.text("detector", "name", c.detector.name);
  v.real("detector", "confidence_threshold", c.detector.confidence_threshold, 0.0, 1.0);
  v.integer("detector", "min_visible_pixels", c.detector.min_visible_pixels, 0, 10000000);
  v.real("detector", "full_confidence_pixels", c.detector.full_confidence_pixels, 1.0, 1e8);
  v.real("detector", "confidence_noise", c.detector.confidence_noise, 0.0, 1.0);
  v.real("detector", "false_positive_rate", c.detector.false_positive_rate, 0.0, 1.0);
  v.real("detector", "false_positive_confidence", c.detector.false_positive_confidence, 0.0, 1.0);
  v.real("detector", "false_positive_spread", c.detector.false_positive_spread, 0.0, 1.0);

  v.text("planner", "policy", c.planner.policy);
  v.real("planner", "hemisphere_radius", c.planner.hemisphere_radius, 0.05, 5.0);
  v.integer("planner", "num_candidates", c.planner.num_candidates, 1, 100000);
  v.real("planner", "min_elevation_deg", c.planner.min_elevation_deg, 0.0, 90.0);
  v.real("planner", "initial_azimuth_deg", c.planner.initial_azimuth_deg, -360.0, 360.0);
  v.real("planner", "initial_elevation_deg", c.planner.initial_elevation_deg, 0.0, 90.0);
  v.real("planner", "alpha", c.planner.alpha, 0.0, 1.0);
  v.integer("planner", "max_views", c.planner.max_views, 1, 1000);
  v.boolean("planner", "grasp_at_budget", c.planner.grasp_at_budget);
  v.boolean("planner", "count_unobserved", c.planner.count_unobserved);
  v.integer("planner", "ray_stride_px", c.planner.ray_stride_px, 0, 1000);
  v.real("planner", "rate_hz", c.planner.rate_hz, 0.01, 100.0);
  v.real("planner", "reached_radius", c.planner.reached_radius, 0.0, 1.0);
  v.real("planner", "min_gain", c.planner.min_gain, 0.0, 1.0);
  v.real("planner", "switch_margin", c.planner.switch_margin, 0.0, 1e9);

  v.text("grasp", "detector", c.grasp.detector);
  v.real("grasp", "quality_threshold", c.grasp.quality_threshold, 0.0, 1.0);
  v.integer("grasp", "stability_window", c.grasp.stability_window, 1, 1000);
  v.real("grasp", "stability_radius_voxels", c.grasp.stability_radius_voxels, 0.0, 100.0);
  v.boolean("grasp", "stability_consecutive", c.grasp.stability_consecutive);
  v.choice("grasp", "stability_rule", c.grasp.stability_rule, {"position", "quality"});
  v.integer("grasp", "target_contact_voxels", c.grasp.target_contact_voxels, -1, 10);
  v.real("grasp", "friction_coefficient", c.grasp.friction_coefficient, 0.0, 10.0);
  v.integer("grasp", "tilted_approaches", c.grasp.tilted_approaches, 0, 16);
  v.real("grasp", "tilted_approach_deg", c.grasp.tilted_approach_deg, 0.0, 60.0);
  v.path("grasp", "vgn_model", c.grasp.vgn_model);
  v.path("grasp", "quality_model", c.grasp.quality_model);

  v.real("motion", "linear_velocity", c.motion.linear_velocity, 1e-4, 1.7);
  v.real("motion", "angular_velocity", c.motion.angular_velocity, 1e-4, 2.5);
  v.real("motion", "frame_rate", c.motion.frame_rate, 0.0, 1000.0);

  v.real("execution", "pregrasp_distance", c.execution.pregrasp_distance, 0.0, 1.0);
  v.real("execution", "approach_velocity", c.execution.approach_velocity, 1e-4, 1.7);
  v.real("execution", "grasp_force", c.execution.grasp_force, 0.0, 140.0);
  v.real("execution", "gripper_speed", c.execution.gripper_speed, 1e-4, 0.2);
  v.real("execution", "lift_height", c.execution.lift_height, 0.0, 1.0);
  v.real("execution", "hold_time", c.execution.hold_time, 0.0, 60.0);
  v.real("execution", "success_height", c.execution.success_height, 0.0, 1.0);
  v.boolean("execution", "try_turned_grasp", c.execution.try_turned_grasp);

  v.text("physics", "backend", c.physics.backend);
  v.real("physics", "time_step", c.physics.time_step, 1e-5, 0.05);
  v.real("physics", "friction", c.physics.friction, 0.0, 10.0);
  v.real("physics", "table_friction", c.physics.table_friction, 0.0, 10.0);
  v.real("physics", "rolling_friction", c.physics.rolling_friction, 0.0, 1.0);
  v.real("physics", "contact_erp", c.physics.contact_erp, 0.0, 1.0);
  v.real("physics", "contact_cfm", c.physics.contact_cfm, 0.0, 1.0);
  v.real("physics", "settle_time", c.physics.settle_time, 0.0, 100.0);
  v.real("physics", "sleep_speed", c.physics.sleep_speed, 0.0, 0.1);
  v.real("physics", "sleep_angular_speed", c.physics.sleep_angular_speed, 0.0, 1.0);
  v.real("physics", "sleep_time", c.physics.sleep_time, 0.0, 10.0);
}

std::string key_of(const char* section, const char* name) {
  return std::string(section) + "." + name;
}

std::string format_double(double x) {
  std::ostringstream os;
  os.precision(17);
  os << x;
  std::string s = os.str();
  // Keep a decimal point so YAML readers see a float.
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

// A string as a YAML scalar that reads back as the same string: plain when that is unambiguous
// (names such as "semantic" or "geometric-bbox", as data/configs/paper.yaml writes them), else
// double-quoted. Plain text such as "a: b", "x #y" or "~" would be read back as something else.
std::string yaml_string(const std::string& v) {
  const bool plain_chars = !v.empty() && std::all_of(v.begin(), v.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' ||
           c == '/';
  });
  static const std::set<std::string> kNullLike = {"null", "Null", "NULL"};
  if (plain_chars && v[0] != '-' && v[0] != '.' && !kNullLike.count(v)) return v;
  std::string out = "\"";
  for (const char c : v) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (u < 0x20 || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\x%02x", u);
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

[[noreturn]] void fail(const std::string& source, const std::string& key, const std::string& what) {
  throw ConfigError(source + ": " + key + ": " + what);
}

// Reads scalar values given as YAML nodes.
struct YamlReader {
  const YAML::Node& root;
  const std::string& source;
  std::set<std::string> seen;

  // An undefined node when the key is absent (a default-constructed YAML::Node is a defined null).
  YAML::Node find(const char* section, const char* name) {
    const YAML::Node sec = root[section];
    if (!sec.IsDefined() || !sec.IsMap() || !sec[name].IsDefined())
      return YAML::Node(YAML::NodeType::Undefined);
    seen.insert(key_of(section, name));
    return sec[name];
  }
  double parse_real(const YAML::Node& n, const std::string& key) {
    if (!n.IsScalar()) fail(source, key, "expected a number");
    try {
      const double x = n.as<double>();
      if (!std::isfinite(x))
        fail(source, key, "expected a finite number, got '" + n.Scalar() + "'");
      return x;
    } catch (const YAML::Exception&) {
      fail(source, key, "expected a number, got '" + n.Scalar() + "'");
    }
  }
  void real(const char* s, const char* k, double& out, double, double) {
    if (auto n = find(s, k)) out = parse_real(n, key_of(s, k));
  }
  void integer(const char* s, const char* k, int& out, int, int) {
    const auto n = find(s, k);
    if (!n) return;
    const std::string key = key_of(s, k);
    if (!n.IsScalar()) fail(source, key, "expected an integer");
    try {
      const long long v = n.as<long long>();
      if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
        fail(source, key, "integer out of range: " + n.Scalar());
      out = static_cast<int>(v);
    } catch (const YAML::Exception&) {
      fail(source, key, "expected an integer, got '" + n.Scalar() + "'");
    }
  }
  void boolean(const char* s, const char* k, bool& out) {
    const auto n = find(s, k);
    if (!n) return;
    try {
      if (!n.IsScalar()) throw YAML::Exception(YAML::Mark(), "");
      out = n.as<bool>();
    } catch (const YAML::Exception&) {
      fail(source, key_of(s, k), "expected true or false");
    }
  }
  void text(const char* s, const char* k, std::string& out) {
    const auto n = find(s, k);
    if (!n) return;
    if (!n.IsScalar()) fail(source, key_of(s, k), "expected a string");
    out = n.Scalar();
  }
  // A path may be left empty (`key:` or `key: ""`): not set.
  void path(const char* s, const char* k, std::string& out) {
    const auto n = find(s, k);
    if (n && n.IsNull()) {
      out.clear();
      return;
    }
    text(s, k, out);
  }
  void choice(const char* s, const char* k, std::string& out, std::initializer_list<const char*>) {
    text(s, k, out);
  }
  void vec3(const char* s, const char* k, Eigen::Vector3d& out) {
    const auto n = find(s, k);
    if (!n) return;
    const std::string key = key_of(s, k);
    if (!n.IsSequence() || n.size() != 3)
      fail(source, key, "expected a list of 3 numbers [x, y, z]");
    for (int i = 0; i < 3; ++i) out[i] = parse_real(n[i], key + "[" + std::to_string(i) + "]");
  }
};

// Range checks, shared by validate().
struct Validator {
  std::string source = "config";
  void real(const char* s, const char* k, const double& v, double lo, double hi) {
    if (!std::isfinite(v) || v < lo || v > hi)
      fail(source, key_of(s, k),
           "value " + format_double(v) + " out of range [" + format_double(lo) + ", " +
               format_double(hi) + "]");
  }
  void integer(const char* s, const char* k, const int& v, int lo, int hi) {
    if (v < lo || v > hi)
      fail(source, key_of(s, k),
           "value " + std::to_string(v) + " out of range [" + std::to_string(lo) + ", " +
               std::to_string(hi) + "]");
  }
  void boolean(const char*, const char*, const bool&) {}
  void text(const char* s, const char* k, const std::string& v) {
    if (v.empty()) fail(source, key_of(s, k), "must not be empty");
  }
  void path(const char*, const char*, const std::string&) {}  // empty = not set; checked on use
  void choice(const char* s, const char* k, const std::string& v,
              std::initializer_list<const char*> allowed) {
    std::string list;
    for (const char* a : allowed) {
      if (v == a) return;
      list += (list.empty() ? "" : ", ") + std::string(a);
    }
    fail(source, key_of(s, k), "unknown value '" + v + "'; expected one of: " + list);
  }
  void vec3(const char* s, const char* k, const Eigen::Vector3d& v) {
    if (!v.allFinite()) fail(source, key_of(s, k), "expected finite numbers");
  }
};

struct Emitter {
  std::ostringstream out;
  std::string current;
  void section(const char* s) {
    if (current != s) {
      out << s << ":\n";
      current = s;
    }
  }
  void real(const char* s, const char* k, const double& v, double, double) {
    section(s);
    out << "  " << k << ": " << format_double(v) << "\n";
  }
  void integer(const char* s, const char* k, const int& v, int, int) {
    section(s);
    out << "  " << k << ": " << v << "\n";
  }
  void boolean(const char* s, const char* k, const bool& v) {
    section(s);
    out << "  " << k << ": " << (v ? "true" : "false") << "\n";
  }
  void text(const char* s, const char* k, const std::string& v) {
    section(s);
    out << "  " << k << ": " << yaml_string(v) << "\n";
  }
  void path(const char* s, const char* k, const std::string& v) { text(s, k, v); }
  void choice(const char* s, const char* k, const std::string& v,
              std::initializer_list<const char*>) {
    text(s, k, v);
  }
  void vec3(const char* s, const char* k, const Eigen::Vector3d& v) {
    section(s);
    out << "  " << k << ": [" << format_double(v.x()) << ", " << format_double(v.y()) << ", "
        << format_double(v.z()) << "]\n";
  }
};

struct KeyLister {
  std::vector<std::string> keys;
  void real(const char* s, const char* k, double&, double, double) { keys.push_back(key_of(s, k)); }
  void integer(const char* s, const char* k, int&, int, int) { keys.push_back(key_of(s, k)); }
  void boolean(const char* s, const char* k, bool&) { keys.push_back(key_of(s, k)); }
  void text(const char* s, const char* k, std::string&) { keys.push_back(key_of(s, k)); }
  void path(const char* s, const char* k, std::string&) { keys.push_back(key_of(s, k)); }
  void choice(const char* s, const char* k, std::string&, std::initializer_list<const char*>) {
    keys.push_back(key_of(s, k));
  }
  void vec3(const char* s, const char* k, Eigen::Vector3d&) { keys.push_back(key_of(s, k)); }
};

void check_known_keys(const YAML::Node& root, const std::string& source) {
  if (!root || root.IsNull()) return;
  if (!root.IsMap())
    throw ConfigError(source + ": expected a mapping of sections at the top level");
  std::set<std::string> known;
  std::set<std::string> sections;
  for (const auto& k : config_keys()) {
    known.insert(k);
    sections.insert(k.substr(0, k.find('.')));
  }
  // Keys must be plain scalars (a YAML key may be a list or a map); a repeated key would silently
  // shadow the other, so it is an error too.
  auto key_text = [&](const YAML::Node& key, const std::string& where) {
    if (!key.IsScalar())
      throw ConfigError(source + ": " + where +
                        "expected plain keys, got a list or mapping as a key");
    return key.Scalar();
  };
  std::set<std::string> seen_sections;
  for (const auto& sec : root) {
    const std::string name = key_text(sec.first, "");
    if (!seen_sections.insert(name).second)
      throw ConfigError(source + ": section '" + name + "' appears twice (line " +
                        std::to_string(sec.first.Mark().line + 1) + ")");
    if (!sections.count(name)) {
      std::string list;
      for (const auto& s : sections) list += (list.empty() ? "" : ", ") + s;
      throw ConfigError(source + ": unknown section '" + name + "'; known sections: " + list);
    }
    if (sec.second.IsNull()) continue;
    if (!sec.second.IsMap())
      throw ConfigError(source + ": " + name + ": expected a mapping of keys");
    std::set<std::string> seen_keys;
    for (const auto& kv : sec.second) {
      const std::string key = name + "." + key_text(kv.first, name + ": ");
      if (!known.count(key)) throw ConfigError(source + ": unknown key '" + key + "'");
      if (!seen_keys.insert(key).second)
        throw ConfigError(source + ": " + key + ": appears twice (line " +
                          std::to_string(kv.first.Mark().line + 1) + ")");
    }
  }
}

}  // namespace

std::vector<std::string> config_keys() {
  Config c;
  KeyLister lister;
  visit_fields(c, lister);
  return lister.keys;
}

void Config::validate() const {
  Validator v;
  visit_fields(const_cast<Config&>(*this), v);
  if (camera.far <= camera.near)
    throw ConfigError("config: camera.far (" + format_double(camera.far) +
                      ") must be greater than camera.near (" + format_double(camera.near) + ")");
}

Config parse_config(const std::string& yaml_text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + ": invalid YAML at line " + std::to_string(e.mark.line + 1) + ": " +
                      e.msg);
  }
  check_known_keys(root, source);
  Config config;
  if (root && !root.IsNull()) {
    YamlReader reader{root, source, {}};
    visit_fields(config, reader);
  }
  try {
    config.validate();
  } catch (const ConfigError& e) {
    std::string msg = e.what();
    const std::string prefix = "config: ";
    if (msg.rfind(prefix, 0) == 0) msg = msg.substr(prefix.size());
    throw ConfigError(source + ": " + msg);
  }
  return config;
}

Config load_config(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open configuration file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse_config(buffer.str(), path);
}

void apply_override(Config* config, const std::string& assignment) {
  const auto eq = assignment.find('=');
  const auto dot = assignment.find('.');
  if (eq == std::string::npos || dot == std::string::npos || dot > eq)
    throw ConfigError("--set '" + assignment + "': expected section.key=value");
  const std::string section = assignment.substr(0, dot);
  const std::string name = assignment.substr(dot + 1, eq - dot - 1);
  const std::string value = assignment.substr(eq + 1);
  // Reuse the YAML path: merge the single key into the current configuration.
  YAML::Node current = YAML::Load(to_yaml(*config));
  YAML::Node parsed;
  try {
    parsed = YAML::Load(value);
  } catch (const YAML::Exception& e) {
    throw ConfigError("--set " + section + "." + name + ": cannot parse value '" + value + "'");
  }
  const std::string key = section + "." + name;
  const auto keys = config_keys();
  if (std::find(keys.begin(), keys.end(), key) == keys.end())
    throw ConfigError("--set: unknown key '" + key + "'");
  current[section][name] = parsed;
  YAML::Emitter em;
  em << current;
  *config = parse_config(em.c_str(), "--set " + key);
}

std::string to_yaml(const Config& config) {
  Emitter e;
  visit_fields(const_cast<Config&>(config), e);
  return e.out.str();
}

}  // namespace nbvgrasp
