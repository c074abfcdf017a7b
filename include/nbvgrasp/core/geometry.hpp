#pragma once

#include <string>

#include <Eigen/Geometry>

namespace nbvgrasp {

/// Rigid transform. Named T_<to>_<from>: T_world_camera maps camera coordinates into the world.
using Pose = Eigen::Isometry3d;

/// Builds a pose from a translation and a quaternion given as (x, y, z, w). The quaternion must be
/// finite and of unit norm within 1e-6 (it is then normalised); otherwise InputError names `what`.
Pose pose_from_xyz_quat(const Eigen::Vector3d& position, const Eigen::Vector4d& quat_xyzw,
                        const std::string& what = "pose");

/// Parses "x,y,z,qx,qy,qz,qw" (7 comma-separated numbers) into a pose.
Pose parse_pose(const std::string& text, const std::string& what = "pose");

/// Formats a pose as "x,y,z,qx,qy,qz,qw" with round-trip precision.
std::string format_pose(const Pose& pose);

/// Quaternion coefficients (x, y, z, w) of a pose's rotation, with w >= 0 for a unique
/// representation.
Eigen::Vector4d quat_xyzw(const Pose& pose);

/// Camera pose (OpenCV optical frame: x right, y down, z forward) at `eye` looking at `target`.
/// The image "up" (-y) is aligned as well as possible with `up`; when the view direction is
/// parallel to `up`, the world x axis is used as a fallback so the result is always a valid
/// rotation.
Pose look_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
             const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ());

/// Interpolates between two poses: linear in translation, slerp in rotation; t in [0, 1].
Pose interpolate(const Pose& a, const Pose& b, double t);

/// Rotation angle (rad) of a^-1 * b, in [0, pi].
double rotation_distance(const Pose& a, const Pose& b);

/// Translation distance (m) between two poses.
double translation_distance(const Pose& a, const Pose& b);

/// True when every entry of the pose's matrix is finite and its rotation is orthonormal within tol.
bool is_valid_pose(const Pose& pose, double tol = 1e-6);

inline double deg_to_rad(double deg) { return deg * M_PI / 180.0; }
inline double rad_to_deg(double rad) { return rad * 180.0 / M_PI; }

}  // namespace nbvgrasp

namespace nbvgrasp {

/// Camera pose on a sphere of `radius` around `center`, looking at the centre. Azimuth is measured
/// in the world xy-plane from +x (180 deg = the robot side, -x from the centre), elevation from the
/// xy-plane (90 deg = straight above). The image is upright (image up toward world +z) except at
/// the pole, where image up points toward +x (away from the robot base).
Pose hemisphere_view(const Eigen::Vector3d& center, double radius, double azimuth_rad,
                     double elevation_rad);

}  // namespace nbvgrasp
