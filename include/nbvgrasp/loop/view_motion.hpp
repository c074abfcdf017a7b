#pragma once

#include <optional>
#include <string>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/robot/cartesian_controller.hpp"
#include "nbvgrasp/robot/panda_model.hpp"

namespace nbvgrasp::loop {

/// Drives the camera toward the current target view x_d, one control period at a time, so that the
/// policy can re-plan x_d while the arm moves (DESIGN section 6).
///
/// Cartesian mode (the default): the camera follows the great-circle arc on the view hemisphere
/// from where it was when x_d was set, at motion.linear_velocity (slower when the rotation would
/// exceed motion.angular_velocity), looking at the workspace centre; CartesianVelocityController
/// tracks the moving reference with the arc's velocity as feed-forward. When the camera falls more
/// than 3 cm behind the reference (e.g. a joint pinned at its limit), or has not arrived 3 s after
/// the reference did, the rest of the way runs in joint space: a straight line to an IK solution of
/// x_d (kept away from the joint limits where one exists), timed so that the camera runs near the
/// linear speed and no joint exceeds 0.5 rad/s. Once at x_d (2 mm, 1 deg) or when joint space
/// cannot get closer, the motion holds.
///
/// All poses are the planner's belief (the believed camera extrinsic); the engine executes the
/// joint velocities.
class ViewMotion {
 public:
  enum class Mode { kHold, kCartesian, kJoint };

  ViewMotion(const robot::PandaModel& believed, const Config& config, double control_period);

  /// Sets x_d. A target other than the current one restarts the path at `q` (the arm's joints).
  void set_target(const Pose& T_world_camera_target, const robot::Joints& q);
  /// Joint velocities for the next control period at `q`; nullopt = hold the current position.
  std::optional<robot::Joints> command(const robot::Joints& q);

  Mode mode() const { return mode_; }
  /// "cartesian" or "joint": the way the latest target was approached ("" before any).
  const std::string& mode_used() const { return mode_used_; }
  bool holding() const { return mode_ == Mode::kHold; }
  const std::optional<Pose>& target() const { return target_; }
  /// The believed camera is at `target` within 2 mm and 1 degree.
  bool at(const robot::Joints& q, const Pose& target) const;

 private:
  void start_joint_space(const robot::Joints& q);

  const robot::PandaModel& believed_;
  Eigen::Vector3d center_;
  double linear_velocity_;
  double angular_velocity_;
  double dt_;
  robot::CartesianVelocityController controller_;
  Mode mode_ = Mode::kHold;
  std::string mode_used_;
  std::optional<Pose> target_;
  std::optional<robot::HemisphereArc> arc_;
  double duration_ = 0.0;                       // of the current arc or joint line (s)
  double speed_ = 0.0;                          // along the arc (m/s)
  double elapsed_ = 0.0;                        // since the current arc or joint line started (s)
  robot::Joints q0_ = robot::Joints::Zero();    // joint line start
  robot::Joints goal_ = robot::Joints::Zero();  // joint line end
};

}  // namespace nbvgrasp::loop
