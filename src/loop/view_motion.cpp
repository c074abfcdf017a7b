#include "nbvgrasp/loop/view_motion.hpp"

#include <algorithm>
#include <cmath>

namespace nbvgrasp::loop {
namespace {

// The arc is given up when the camera is this far behind its reference (m) ...
constexpr double kMaxTrackingError = 0.03;
// ... or this long (s) after the reference arrived without the camera.
constexpr double kArrivalGrace = 3.0;
// The joint-space fallback keeps its goal this far inside the joint limits (rad) where it can,
// measures the camera path at this many points, caps joint speeds at this (rad/s), tracks its
// reference with this gain (1/s) and gives up this long (s) after the reference arrived.
constexpr double kFallbackLimitMargin = 0.1;
constexpr int kFallbackPathSamples = 20;
constexpr double kFallbackJointSpeed = 0.5;
constexpr double kJointTrackingGain = 10.0;
constexpr double kJointGrace = 2.0;

robot::CartesianControllerOptions controller_options(const Config& config) {
  robot::CartesianControllerOptions o;
  // Headroom above the reference speed so that the proportional term can catch up.
  o.max_linear_speed = std::max(2.0 * config.motion.linear_velocity, 1e-3);
  o.max_angular_speed = 2.0 * config.motion.angular_velocity;
  return o;
}

}  // namespace

ViewMotion::ViewMotion(const robot::PandaModel& believed, const Config& config,
                       double control_period)
    : believed_(believed),
      center_(config.workspace.center()),
      linear_velocity_(config.motion.linear_velocity),
      angular_velocity_(config.motion.angular_velocity),
      dt_(control_period),
      controller_(believed, robot::Frame::kCamera, controller_options(config)) {}

bool ViewMotion::at(const robot::Joints& q, const Pose& target) const {
  const Pose now = believed_.forward(q, robot::Frame::kCamera);
  return translation_distance(now, target) < 0.002 &&
         rotation_distance(now, target) < deg_to_rad(1.0);
}

void ViewMotion::set_target(const Pose& target, const robot::Joints& q) {
  if (target_ && target_->isApprox(target, 0.0)) return;  // same x_d: keep going
  target_ = target;
  elapsed_ = 0.0;
  if (at(q, target)) {
    mode_ = Mode::kHold;
    return;
  }
  const Pose start = believed_.forward(q, robot::Frame::kCamera);
  arc_.emplace(center_, start, target);
  duration_ =
      std::max(arc_->length() / linear_velocity_, arc_->rotation_angle() / angular_velocity_);
  speed_ = duration_ > 0 ? arc_->length() / duration_ : 0.0;
  mode_ = Mode::kCartesian;
  mode_used_ = "cartesian";
}

void ViewMotion::start_joint_space(const robot::Joints& q) {
  robot::IkOptions o;
  o.limit_margin = kFallbackLimitMargin;
  std::optional<robot::Joints> goal = believed_.solve_ik(*target_, robot::Frame::kCamera, q, o);
  if (!goal) goal = believed_.solve_ik(*target_, robot::Frame::kCamera, q);
  if (!goal) {
    mode_ = Mode::kHold;  // nowhere closer to go; the record keeps the reached pose
    return;
  }
  q0_ = q;
  goal_ = *goal;
  double length = 0.0;
  Eigen::Vector3d prev = believed_.forward(q0_, robot::Frame::kCamera).translation();
  for (int k = 1; k <= kFallbackPathSamples; ++k) {
    const robot::Joints qk = q0_ + (goal_ - q0_) * (static_cast<double>(k) / kFallbackPathSamples);
    const Eigen::Vector3d p = believed_.forward(qk, robot::Frame::kCamera).translation();
    length += (p - prev).norm();
    prev = p;
  }
  duration_ = std::max(
      {length / linear_velocity_, (goal_ - q0_).cwiseAbs().maxCoeff() / kFallbackJointSpeed, dt_});
  elapsed_ = 0.0;
  mode_ = Mode::kJoint;
  mode_used_ = "joint";
}

std::optional<robot::Joints> ViewMotion::command(const robot::Joints& q) {
  if (mode_ == Mode::kCartesian) {
    if (elapsed_ >= duration_ && at(q, *target_)) {
      mode_ = Mode::kHold;
    } else {
      const double fraction = duration_ > 0 ? std::min(elapsed_ / duration_, 1.0) : 1.0;
      const Pose reference = arc_->at_fraction(fraction);
      const Pose now = believed_.forward(q, robot::Frame::kCamera);
      if (translation_distance(now, reference) > kMaxTrackingError ||
          elapsed_ > duration_ + kArrivalGrace) {
        start_joint_space(q);
      } else {
        const robot::Twist ff = fraction < 1.0 ? arc_->velocity(fraction * arc_->length(), speed_)
                                               : robot::Twist::Zero();
        elapsed_ += dt_;
        return controller_.joint_velocities(q, reference, dt_, ff);
      }
    }
  }
  if (mode_ == Mode::kJoint) {
    const double f = std::min(elapsed_ / duration_, 1.0);
    if ((f >= 1.0 && (q - goal_).cwiseAbs().maxCoeff() < 1e-3) ||
        elapsed_ > duration_ + kJointGrace) {
      mode_ = Mode::kHold;
    } else {
      const robot::Joints q_ref = q0_ + (goal_ - q0_) * f;
      const robot::Joints ff =
          f < 1.0 ? robot::Joints((goal_ - q0_) / duration_) : robot::Joints::Zero();
      elapsed_ += dt_;
      return robot::Joints(ff + kJointTrackingGain * (q_ref - q));
    }
  }
  return std::nullopt;
}

}  // namespace nbvgrasp::loop
