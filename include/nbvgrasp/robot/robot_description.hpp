#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/geometry.hpp"

namespace nbvgrasp::robot {

/// Joint vector of the Panda arm (7 revolute joints).
using Joints = Eigen::Matrix<double, 7, 1>;

/// One row of the modified (Craig) DH table: T_{i-1,i} = Rx(alpha) Tx(a) Rz(theta) Tz(d), with
/// theta = q_i for a joint row and 0 for the fixed flange row.
struct DhRow {
  double a = 0.0;
  double d = 0.0;
  double alpha = 0.0;
};

struct JointLimits {
  Joints lower = Joints::Zero();
  Joints upper = Joints::Zero();
  Joints velocity = Joints::Zero();  ///< |dq| (rad/s)
  Joints torque = Joints::Zero();    ///< |tau| (N m)
};

/// Rigid-body inertial of one link: mass (kg), centre of mass in the link frame (m) and the inertia
/// tensor about the COM in link-frame axes (kg m^2). Simbody wants inertia about the body origin:
/// shift it with the parallel-axis theorem.
struct LinkInertial {
  std::string name;
  double mass = 0.0;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
};

/// Capsule (radius, length) of the robot's self-collision model; axis and placement per link are
/// the backends' business (the table gives sizes only).
struct Capsule {
  double radius = 0.0;
  double length = 0.0;
};

/// Franka Hand geometry in the hand frame (z = approach, fingers move along +-y).
struct HandGeometry {
  double tcp_offset = 0.1034;
  double finger_origin_z = 0.0584;
  double finger_travel = 0.04;
  double finger_velocity = 0.2;
  Eigen::Vector3d pad_size{0.0175, 0.0152, 0.0185};
  double pad_center_z = 0.04525;  ///< in the finger frame
  Eigen::Vector3d palm_size{0.06, 0.2, 0.066};
  double max_width = 0.08;
  double finger_depth = 0.05;
};

/// Everything data/robots/panda.yaml says about the robot. Loaded once; PandaModel computes with
/// it.
struct RobotDescription {
  std::string name = "panda";
  std::string source;       ///< file it was loaded from ("" for built-in values)
  std::array<DhRow, 8> dh;  ///< joints 1..7, then the fixed flange row
  JointLimits limits;
  double max_linear_velocity = 1.7;  ///< Cartesian limits (m/s, rad/s)
  double max_angular_velocity = 2.5;
  Joints ready = Joints::Zero();         ///< "ready" configuration of the Franka tools
  Joints active_grasp = Joints::Zero();  ///< start configuration of active_grasp (Breyer et al.)
  std::vector<LinkInertial> inertials;   ///< link1..link7, hand, finger (each finger)
  std::vector<std::pair<std::string, std::vector<Capsule>>> capsules;
  Pose T_flange_hand = Pose::Identity();
  HandGeometry hand;
  Pose T_hand_camera = Pose::Identity();  ///< camera optical frame in the hand frame

  /// The inertial named `link` ("link1".."link7", "hand", "finger"); throws NotFoundError.
  const LinkInertial& inertial(const std::string& link) const;
  /// Largest capsule radius listed for `link` (m); 0 when it has none. The engines' link collision
  /// geometry and the trial's arm-table check use it.
  double link_radius(const std::string& link) const;
};

/// Rotation from URDF-style fixed-axis roll, pitch, yaw: R = Rz(yaw) Ry(pitch) Rx(roll).
Eigen::Matrix3d rotation_from_rpy(const Eigen::Vector3d& rpy);

/// Loads a robot description YAML (the format of data/robots/panda.yaml). Missing fields, wrong
/// sizes, non-finite numbers, lower > upper limits or non-positive masses throw InputError naming
/// the file and the field.
RobotDescription load_robot_description(const std::string& path);

/// default_data_dir() + "/robots/panda.yaml".
std::string default_robot_description_path();

}  // namespace nbvgrasp::robot
