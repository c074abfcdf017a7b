#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/aabb.hpp"
#include "nbvgrasp/core/geometry.hpp"

namespace nbvgrasp::grasp {

/// One parallel-jaw grasp (VGN convention, DESIGN section 2). The grasp frame has its origin at the
/// TCP, midway between the finger pads; z is the approach direction (the hand moves along +z to
/// reach the grasp), y the closing direction (the fingers move along +-y), x = y cross z.
struct Grasp {
  Pose pose = Pose::Identity();  ///< T_world_grasp
  double width = 0.0;    ///< finger opening at the grasp (m): distance between the two contacts
  double quality = 0.0;  ///< in [0, 1], higher is better

  Eigen::Vector3d position() const { return pose.translation(); }
  Eigen::Vector3d approach() const { return pose.linear().col(2); }
  Eigen::Vector3d closing() const { return pose.linear().col(1); }
  /// The planned contacts, position -+ width / 2 along the closing axis (the -y finger's first).
  std::array<Eigen::Vector3d, 2> contacts() const {
    const Eigen::Vector3d half = 0.5 * width * closing();
    return {position() - half, position() + half};
  }
};

/// Sorts by quality, best first; equal qualities keep their relative order (deterministic output).
void sort_by_quality(std::vector<Grasp>* grasps);

/// Grasp frame with z = `approach` and y = `closing` (both in world coordinates). `closing` is
/// orthogonalised against `approach`; both must be non-zero and not parallel (asserted).
Pose grasp_pose(const Eigen::Vector3d& position, const Eigen::Vector3d& approach,
                const Eigen::Vector3d& closing);

/// Franka Hand geometry in the grasp frame (origin at the TCP, z = approach, y = closing), from
/// data/robots/panda.yaml and reference/panda_and_camera.md. In the hand frame the TCP is at z =
/// 0.1034; grasp-frame z = hand z - 0.1034, x and y are the hand's.
///
/// Parts (axis-aligned boxes in the grasp frame):
/// - fingers: x in +-finger_half_x, z in [finger_base_z, finger_tip_z], inner faces at y =
/// +-opening / 2,
///   finger_thickness thick outward along y. Rubber pads: x in +-pad_half_x, z in pad_center_z +-
///   pad_half_z.
/// - palm: the hand body between the flange and the finger bases (hand z 0 .. 0.066).
/// - camera: the eye-in-hand D435 on its bracket on the hand's +x face (data/robots/panda.yaml
/// camera).
struct HandModel {
  double max_width = 0.08;         ///< maximum opening (2 x 0.04 m finger travel)
  double finger_depth = 0.05;      ///< VGN finger depth along the approach
  double finger_half_x = 0.00875;  ///< half of the 0.0175 m finger/pad width
  double finger_thickness = 0.0152;
  double finger_tip_z = 0.0095;    ///< pad lower edge: hand z 0.1129
  double finger_base_z = -0.0374;  ///< palm face: hand z 0.066
  double pad_half_x = 0.00875;
  double pad_half_z = 0.00925;    ///< pad height 0.0185 m
  double pad_center_z = 0.00025;  ///< hand z 0.0584 + 0.04525
  Aabb palm{Eigen::Vector3d(-0.03, -0.1, -0.1034), Eigen::Vector3d(0.03, 0.1, -0.0374)};
  Aabb camera{Eigen::Vector3d(0.0375, -0.045, -0.0714), Eigen::Vector3d(0.0625, 0.045, -0.0414)};
  bool include_camera = true;

  /// Finger box (grasp frame) at an opening; side = -1 for the finger on the -y side, +1 for +y.
  Aabb finger(double opening, int side) const;
  /// Every hand part at an opening, grasp frame: palm, camera (if included), both fingers.
  std::vector<Aabb> parts(double opening) const;
};

}  // namespace nbvgrasp::grasp
