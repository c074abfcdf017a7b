#include "nbvgrasp/robot/cartesian_controller.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::robot {
namespace {

void cap_norm(Eigen::Ref<Eigen::Vector3d> v, double cap) {
  const double n = v.norm();
  if (n > cap) v *= cap / n;
}

}  // namespace

CartesianVelocityController::CartesianVelocityController(const PandaModel& model, Frame frame,
                                                         CartesianControllerOptions options)
    : model_(model), frame_(frame), options_(options) {
  if (!(options_.max_linear_speed > 0) || !(options_.max_angular_speed > 0))
    throw InputError("CartesianVelocityController: speed caps must be positive");
  if (!(options_.velocity_scale > 0 && options_.velocity_scale <= 1))
    throw InputError("CartesianVelocityController: velocity_scale must be in (0, 1]");
}

Twist CartesianVelocityController::twist(const Pose& current, const Pose& target,
                                         const Twist& feed_forward) const {
  const Eigen::Matrix<double, 6, 1> e = pose_error(current, target);
  Twist t;
  t.head<3>() = options_.linear_gain * e.head<3>() + feed_forward.head<3>();
  t.tail<3>() = options_.angular_gain * e.tail<3>() + feed_forward.tail<3>();
  cap_norm(t.head<3>(), options_.max_linear_speed);
  cap_norm(t.tail<3>(), options_.max_angular_speed);
  return t;
}

Joints CartesianVelocityController::joint_velocities(const Joints& q, const Pose& target, double dt,
                                                     const Twist& feed_forward) const {
  return joint_velocities_for_twist(q, twist(model_.forward(q, frame_), target, feed_forward), dt);
}

Joints CartesianVelocityController::joint_velocities_for_twist(const Joints& q, const Twist& twist,
                                                               double dt) const {
  if (!(dt > 0)) throw InputError("CartesianVelocityController: dt must be positive");
  const JointLimits& lim = model_.limits();
  // Velocity bounds from the position limits over one period: never move toward a limit that is
  // within the margin, never step past the margin. Both bounds contain 0.
  Joints lo, hi, vmax;
  for (int i = 0; i < 7; ++i) {
    vmax[i] = options_.velocity_scale * lim.velocity[i];
    lo[i] = std::min(0.0, (lim.lower[i] + options_.limit_margin - q[i]) / dt);
    hi[i] = std::max(0.0, (lim.upper[i] - options_.limit_margin - q[i]) / dt);
  }
  const Jacobian J = model_.jacobian(q, frame_);
  // Damped pseudo-inverse on the free joints; the joint that overshoots its position bound the most
  // is fixed at the bound and the others re-solved for the remaining twist (at most 7 passes).
  Joints dq = Joints::Zero();
  std::array<bool, 7> fixed{};
  for (int pass = 0; pass < 7; ++pass) {
    Jacobian Jf = J;
    Twist rest = twist;
    for (int i = 0; i < 7; ++i)
      if (fixed[i]) {
        rest -= J.col(i) * dq[i];
        Jf.col(i).setZero();
      }
    Eigen::Matrix<double, 6, 6> A = Jf * Jf.transpose();
    A.diagonal().array() += options_.damping;
    const Joints free_dq = Jf.transpose() * A.llt().solve(rest);
    int worst = -1;
    double worst_ratio = 2.0;
    for (int i = 0; i < 7; ++i) {
      if (fixed[i]) continue;
      dq[i] = free_dq[i];
      const double bound = std::clamp(dq[i], lo[i], hi[i]);
      if (bound != dq[i]) {
        const double ratio = std::abs(bound) / std::abs(dq[i]);
        if (ratio < worst_ratio) {
          worst_ratio = ratio;
          worst = i;
        }
      }
    }
    if (worst < 0) break;
    dq[worst] = std::clamp(dq[worst], lo[worst], hi[worst]);
    fixed[worst] = true;
  }
  // Uniform scaling into the velocity limits keeps the Cartesian direction; the position bounds
  // contain 0, so scaling never leaves them. The final clamp only guards rounding.
  double s = 1.0;
  for (int i = 0; i < 7; ++i)
    if (std::abs(dq[i]) > vmax[i]) s = std::min(s, vmax[i] / std::abs(dq[i]));
  dq *= s;
  return dq.cwiseMax(lo.cwiseMax(-vmax)).cwiseMin(hi.cwiseMin(vmax));
}

// --- HemisphereArc ---------------------------------------------------------------------------

HemisphereArc::HemisphereArc(const Eigen::Vector3d& center, const Pose& start, const Pose& end)
    : center_(center) {
  const Eigen::Vector3d a = start.translation() - center;
  const Eigen::Vector3d b = end.translation() - center;
  r0_ = a.norm();
  r1_ = b.norm();
  if (r0_ < 1e-9 || r1_ < 1e-9) throw InputError("HemisphereArc: a view coincides with the centre");
  d0_ = a / r0_;
  const Eigen::Vector3d d1 = b / r1_;
  const Eigen::Vector3d cr = d0_.cross(d1);
  angle_ = std::atan2(cr.norm(), d0_.dot(d1));
  if (cr.norm() > 1e-12) {
    axis_ = cr.normalized();
  } else {
    // Same or opposite direction: for opposite views go over the top (the axis is horizontal).
    axis_ = d0_.cross(Eigen::Vector3d::UnitZ());
    if (axis_.norm() < 1e-9) axis_ = d0_.cross(Eigen::Vector3d::UnitX());
    axis_.normalize();
  }
  R0_ = start.linear();
  const Eigen::Matrix3d transported = Eigen::AngleAxisd(angle_, axis_).toRotationMatrix() * R0_;
  const Eigen::Matrix3d delta = transported.transpose() * end.linear();
  roll_ = std::atan2(delta(1, 0), delta(0, 0));
  const double mean_r = 0.5 * (r0_ + r1_);
  length_ = std::hypot(angle_ * mean_r, r1_ - r0_);
  rotation_angle_ = std::hypot(angle_, roll_);
}

Pose HemisphereArc::at_fraction(double t) const {
  t = std::clamp(t, 0.0, 1.0);
  const Eigen::Matrix3d G = Eigen::AngleAxisd(t * angle_, axis_).toRotationMatrix();
  Pose T = Pose::Identity();
  T.translation() = center_ + ((1 - t) * r0_ + t * r1_) * (G * d0_);
  T.linear() = G * R0_ * Eigen::AngleAxisd(t * roll_, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

Pose HemisphereArc::at(double s) const {
  return at_fraction(length_ > 0 ? s / length_ : (s > 0 ? 1.0 : 0.0));
}

Twist HemisphereArc::velocity(double s, double speed) const {
  Twist v = Twist::Zero();
  if (!(length_ > 0) || s >= length_ || s < 0) return v;
  const double t = s / length_;
  const double dt = speed / length_;  // dt/dtime
  const Eigen::Matrix3d G = Eigen::AngleAxisd(t * angle_, axis_).toRotationMatrix();
  const Eigen::Vector3d d = G * d0_;
  const double r = (1 - t) * r0_ + t * r1_;
  v.head<3>() = ((r1_ - r0_) * d + r * angle_ * axis_.cross(d)) * dt;
  const Eigen::Matrix3d R =
      G * R0_ * Eigen::AngleAxisd(t * roll_, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  v.tail<3>() = (angle_ * axis_ + roll_ * R.col(2)) * dt;
  return v;
}

}  // namespace nbvgrasp::robot
