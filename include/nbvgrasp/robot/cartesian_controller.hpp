#pragma once

#include <Eigen/Core>

#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/robot/panda_model.hpp"

namespace nbvgrasp::robot {

/// Spatial velocity [v; w] in world coordinates (v of the frame's origin).
using Twist = Eigen::Matrix<double, 6, 1>;

struct CartesianControllerOptions {
  double max_linear_speed = 0.05;  ///< m/s (paper Table 1: 5 cm/s)
  double max_angular_speed = 0.5;  ///< rad/s
  double linear_gain = 2.0;        ///< 1/s: speed = gain * distance, capped
  double angular_gain = 2.0;       ///< 1/s
  double damping = 1e-3;           ///< lambda^2 of the damped pseudo-inverse
  double limit_margin = 0.02;      ///< rad kept free before a joint position limit
  double velocity_scale = 1.0;     ///< fraction of the joint velocity limits that may be used
};

/// Moves a frame on the hand (usually the camera or the TCP) toward a target pose: a proportional
/// twist capped at the linear and angular speed limits (plus an optional feed-forward twist when
/// the target itself moves), mapped to joint velocities by the damped pseudo-inverse of the frame's
/// Jacobian. The result never drives a joint past its position limit within one control period and
/// never exceeds the joint velocity limits: the whole vector is scaled down uniformly when a speed
/// limit binds (keeping the Cartesian direction), and single joints are stopped at a position
/// limit. Stateless and const: one instance can serve several arms.
class CartesianVelocityController {
 public:
  CartesianVelocityController(const PandaModel& model, Frame frame,
                              CartesianControllerOptions options = CartesianControllerOptions());

  /// The capped twist that moves `current` toward `target` (plus `feed_forward`, which is not
  /// capped separately: the sum is).
  Twist twist(const Pose& current, const Pose& target,
              const Twist& feed_forward = Twist::Zero()) const;

  /// Joint velocities for one control period of length dt (s) at configuration q.
  Joints joint_velocities(const Joints& q, const Pose& target, double dt,
                          const Twist& feed_forward = Twist::Zero()) const;

  /// Joint velocities realising a given twist of the frame as well as the damped pseudo-inverse and
  /// the limits allow.
  Joints joint_velocities_for_twist(const Joints& q, const Twist& twist, double dt) const;

  Frame frame() const { return frame_; }
  const CartesianControllerOptions& options() const { return options_; }

 private:
  const PandaModel& model_;
  Frame frame_;
  CartesianControllerOptions options_;
};

/// Camera path between two views on the view hemisphere (DESIGN section 6): the camera centre moves
/// on the great-circle arc around `center` (radius interpolated linearly when the two radii
/// differ), the optical axis keeps pointing at `center`, and the roll about the optical axis is
/// interpolated linearly along the arc (the start orientation is parallel-transported along the arc
/// and turned by the growing fraction of the remaining roll difference). Both views should look at
/// `center`; the path starts exactly at `start` when it does and always ends exactly at the end
/// view's position.
class HemisphereArc {
 public:
  /// Throws InputError when a view coincides with the centre.
  HemisphereArc(const Eigen::Vector3d& center, const Pose& start, const Pose& end);

  /// Path length of the camera centre (m).
  double length() const { return length_; }
  /// Total rotation of the camera (rad), for timing the motion under an angular speed cap.
  double rotation_angle() const { return rotation_angle_; }
  /// Camera pose at arc length s, clamped to [0, length()].
  Pose at(double s) const;
  /// Camera pose at fraction t in [0, 1] of the path.
  Pose at_fraction(double t) const;
  /// Velocity twist of the camera at arc length s when moving along the path at `speed` (m/s) of
  /// the camera centre: feed-forward for CartesianVelocityController.
  Twist velocity(double s, double speed) const;

 private:
  Eigen::Vector3d center_;
  Eigen::Vector3d d0_, axis_;  // unit start direction; unit rotation axis of the arc
  double angle_ = 0.0;         // arc angle (rad)
  double r0_ = 0.0, r1_ = 0.0;
  double roll_ = 0.0;  // roll left after parallel transport (rad), about the optical axis
  Eigen::Matrix3d R0_;
  double length_ = 0.0;
  double rotation_angle_ = 0.0;
};

}  // namespace nbvgrasp::robot
