#include "nbvgrasp/robot/robot_description.hpp"

#include <algorithm>

#include <cmath>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"

namespace nbvgrasp::robot {
namespace {

// Reads fields of one YAML file with messages naming the file and the field.
class Reader {
 public:
  explicit Reader(std::string path) : path_(std::move(path)) {}

  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw InputError(path_ + ": field '" + field + "': " + what);
  }

  YAML::Node child(const YAML::Node& node, const std::string& key, const std::string& field) const {
    if (!node.IsMap()) fail(field, "expected a mapping");
    const YAML::Node c = node[key];
    if (!c) fail(field.empty() ? key : field + "." + key, "missing");
    return c;
  }

  double real(const YAML::Node& node, const std::string& field) const {
    double v = 0.0;
    try {
      v = node.as<double>();
    } catch (const YAML::Exception&) {
      fail(field, "expected a number");
    }
    if (!std::isfinite(v)) fail(field, "expected a finite number");
    return v;
  }

  std::vector<double> list(const YAML::Node& node, const std::string& field, std::size_t n) const {
    if (!node.IsSequence()) fail(field, "expected a list of " + std::to_string(n) + " numbers");
    if (node.size() != n)
      fail(field, "expected " + std::to_string(n) + " numbers, got " + std::to_string(node.size()));
    std::vector<double> out(n);
    for (std::size_t i = 0; i < n; ++i)
      out[i] = real(node[i], field + "[" + std::to_string(i) + "]");
    return out;
  }

  Joints joints(const YAML::Node& node, const std::string& field) const {
    const auto v = list(node, field, 7);
    return Eigen::Map<const Joints>(v.data());
  }

  Eigen::Vector3d vec3(const YAML::Node& node, const std::string& field) const {
    const auto v = list(node, field, 3);
    return Eigen::Vector3d(v[0], v[1], v[2]);
  }

  double positive(const YAML::Node& parent, const std::string& key,
                  const std::string& section) const {
    const std::string field = section + "." + key;
    const double v = real(child(parent, key, section), field);
    if (!(v > 0)) fail(field, "expected a positive number, got " + std::to_string(v));
    return v;
  }

 private:
  std::string path_;
};

}  // namespace

Eigen::Matrix3d rotation_from_rpy(const Eigen::Vector3d& rpy) {
  return (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

const LinkInertial& RobotDescription::inertial(const std::string& link) const {
  for (const auto& in : inertials)
    if (in.name == link) return in;
  std::string names;
  for (const auto& in : inertials) names += (names.empty() ? "" : ", ") + in.name;
  throw NotFoundError("robot '" + name + "': no inertial for link '" + link + "' (known: " + names +
                      ")");
}

double RobotDescription::link_radius(const std::string& link) const {
  double r = 0.0;
  for (const auto& [name, list] : capsules)
    if (name == link)
      for (const Capsule& c : list) r = std::max(r, c.radius);
  return r;
}

std::string default_robot_description_path() { return default_data_dir() + "/robots/panda.yaml"; }

RobotDescription load_robot_description(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw InputError(path + ": cannot open the robot description");
  } catch (const YAML::Exception& e) {
    throw InputError(path + ": not valid YAML: " + e.what());
  }
  const Reader r(path);
  if (!root.IsMap()) r.fail("", "expected a mapping at the top level");

  RobotDescription d;
  d.source = path;
  if (root["name"]) d.name = root["name"].as<std::string>();

  const YAML::Node dh = r.child(root, "dh", "");
  if (!dh.IsSequence() || dh.size() != 8) r.fail("dh", "expected 8 rows (7 joints and the flange)");
  for (std::size_t i = 0; i < 8; ++i) {
    const auto row = r.list(dh[i], "dh[" + std::to_string(i) + "]", 3);
    d.dh[i] = DhRow{row[0], row[1], row[2]};
  }

  const YAML::Node lim = r.child(root, "joint_limits", "");
  d.limits.lower = r.joints(r.child(lim, "lower", "joint_limits"), "joint_limits.lower");
  d.limits.upper = r.joints(r.child(lim, "upper", "joint_limits"), "joint_limits.upper");
  d.limits.velocity = r.joints(r.child(lim, "velocity", "joint_limits"), "joint_limits.velocity");
  d.limits.torque = r.joints(r.child(lim, "torque", "joint_limits"), "joint_limits.torque");
  for (int i = 0; i < 7; ++i) {
    const std::string j = "joint " + std::to_string(i + 1);
    if (!(d.limits.lower[i] < d.limits.upper[i]))
      r.fail("joint_limits", j + ": lower limit must be below the upper limit");
    if (!(d.limits.velocity[i] > 0)) r.fail("joint_limits.velocity", j + ": must be positive");
    if (!(d.limits.torque[i] > 0)) r.fail("joint_limits.torque", j + ": must be positive");
  }

  const YAML::Node cart = r.child(root, "cartesian_limits", "");
  d.max_linear_velocity = r.positive(cart, "linear_velocity", "cartesian_limits");
  d.max_angular_velocity = r.positive(cart, "angular_velocity", "cartesian_limits");

  const YAML::Node conf = r.child(root, "configurations", "");
  d.ready = r.joints(r.child(conf, "ready", "configurations"), "configurations.ready");
  d.active_grasp =
      r.joints(r.child(conf, "active_grasp", "configurations"), "configurations.active_grasp");

  const YAML::Node inert = r.child(root, "inertials", "");
  for (const char* link :
       {"link1", "link2", "link3", "link4", "link5", "link6", "link7", "hand", "finger"}) {
    const std::string f = std::string("inertials.") + link;
    const YAML::Node n = r.child(inert, link, "inertials");
    LinkInertial in;
    in.name = link;
    in.mass = r.positive(n, "mass", f);
    in.com = r.vec3(r.child(n, "com", f), f + ".com");
    const auto I = r.list(r.child(n, "inertia", f), f + ".inertia", 6);
    in.inertia << I[0], I[3], I[4], I[3], I[1], I[5], I[4], I[5], I[2];
    if (!(I[0] > 0 && I[1] > 0 && I[2] > 0)) r.fail(f + ".inertia", "diagonal must be positive");
    d.inertials.push_back(in);
  }

  if (const YAML::Node caps = root["capsules"]) {
    if (!caps.IsMap()) r.fail("capsules", "expected a mapping link -> [[radius, length], ...]");
    for (const auto& kv : caps) {
      const std::string link = kv.first.as<std::string>();
      const std::string f = "capsules." + link;
      if (!kv.second.IsSequence()) r.fail(f, "expected a list of [radius, length]");
      std::vector<Capsule> list;
      for (std::size_t i = 0; i < kv.second.size(); ++i) {
        const auto c = r.list(kv.second[i], f + "[" + std::to_string(i) + "]", 2);
        if (!(c[0] > 0 && c[1] >= 0)) r.fail(f, "radius must be positive and length non-negative");
        list.push_back(Capsule{c[0], c[1]});
      }
      d.capsules.emplace_back(link, std::move(list));
    }
  }

  const YAML::Node hand = r.child(root, "hand", "");
  d.T_flange_hand = Pose::Identity();
  d.T_flange_hand.linear() = rotation_from_rpy(
      r.vec3(r.child(hand, "flange_to_hand_rpy", "hand"), "hand.flange_to_hand_rpy"));
  HandGeometry& h = d.hand;
  h.tcp_offset = r.positive(hand, "tcp_offset", "hand");
  h.finger_origin_z = r.positive(hand, "finger_origin_z", "hand");
  h.finger_travel = r.positive(hand, "finger_travel", "hand");
  h.finger_velocity = r.positive(hand, "finger_velocity", "hand");
  h.pad_size = r.vec3(r.child(hand, "pad_size", "hand"), "hand.pad_size");
  h.pad_center_z = r.positive(hand, "pad_center_z", "hand");
  h.palm_size = r.vec3(r.child(hand, "palm_size", "hand"), "hand.palm_size");
  h.max_width = r.positive(hand, "max_width", "hand");
  h.finger_depth = r.positive(hand, "finger_depth", "hand");

  const YAML::Node cam = r.child(root, "camera", "");
  d.T_hand_camera = Pose::Identity();
  d.T_hand_camera.translation() =
      r.vec3(r.child(cam, "hand_to_camera_xyz", "camera"), "camera.hand_to_camera_xyz");
  d.T_hand_camera.linear() = rotation_from_rpy(
      r.vec3(r.child(cam, "hand_to_camera_rpy", "camera"), "camera.hand_to_camera_rpy"));
  return d;
}

}  // namespace nbvgrasp::robot
