#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/rng.hpp"
#include "nbvgrasp/robot/robot_description.hpp"

namespace nbvgrasp::robot {

/// Frames on the hand that FK, the Jacobian and IK can address.
enum class Frame {
  kFlange,  ///< link8: the end of the DH chain
  kHand,    ///< flange * Rz(-pi/4)
  kTcp,     ///< hand * Tz(0.1034): between the finger pads, z = approach
  kCamera,  ///< hand * T_hand_camera: the depth camera's optical frame (OpenCV)
};

const char* frame_name(Frame frame);

/// 6 x 7 geometric Jacobian: rows 0-2 map dq to the linear velocity of the frame's origin, rows 3-5
/// to the angular velocity, both in world (base) coordinates.
using Jacobian = Eigen::Matrix<double, 6, 7>;

/// Options of the damped-least-squares IK.
struct IkOptions {
  double position_tolerance = 1e-5;     ///< m, at the addressed frame's origin
  double orientation_tolerance = 1e-4;  ///< rad
  int max_iterations = 80;              ///< per attempt
  int max_attempts = 8;                 ///< DLS restarts after the analytic sweep found nothing
  int q7_samples = 32;                  ///< q7 values of the analytic sweep (plus the seed's q7)
  double damping = 1e-4;                ///< base damping lambda^2; the squared error is added to it
  double nullspace_gain = 0.2;  ///< pull toward the seed in the Jacobian's null space (0 = off)
  double max_step = 0.4;        ///< largest joint change per iteration (rad)
  double limit_margin = 0.0;    ///< solutions keep this far inside the joint limits (rad)
  std::uint64_t seed = 0;       ///< seed of the random restarts (deterministic)
};

/// Why an IK call ended; filled on success and on failure.
struct IkReport {
  bool success = false;
  std::string reason;  ///< "" on success; otherwise what failed, for a person
  std::string
      method;  ///< "dls-seed", "analytic", "analytic+dls" or "dls-restart": which stage solved it
  int attempts = 0;             ///< DLS attempts
  int iterations = 0;           ///< DLS iterations over all attempts
  double position_error = 0.0;  ///< of the returned (or best) solution
  double orientation_error = 0.0;
};

/// Kinematics of the Panda arm with the Franka Hand and the eye-in-hand camera: forward kinematics
/// of every link frame from the modified DH table, the geometric Jacobian of any frame rigidly
/// attached to the flange, joint limits and inverse kinematics. Thread safe: every method is const.
class PandaModel {
 public:
  /// Uses the description as given (tests, custom mounts).
  explicit PandaModel(RobotDescription description);
  /// Loads data/robots/panda.yaml from the default data directory.
  static PandaModel load_default();

  const RobotDescription& description() const { return description_; }
  const JointLimits& limits() const { return description_.limits; }
  const Joints& ready() const { return description_.ready; }
  const Joints& active_grasp_start() const { return description_.active_grasp; }

  /// World poses of link1..link7 and the flange (link8), index 0 = link1. Link i's frame is joint
  /// i's frame: it rotates about its own z axis.
  std::array<Pose, 8> link_poses(const Joints& q) const;

  /// T_world_frame for the named frame.
  Pose forward(const Joints& q, Frame frame = Frame::kTcp) const;
  /// T_flange_frame: the fixed offset of a named frame from the flange.
  Pose flange_to(Frame frame) const;

  /// Geometric Jacobian of the named frame.
  Jacobian jacobian(const Joints& q, Frame frame = Frame::kTcp) const;
  /// Geometric Jacobian of a frame attached to the flange at T_flange_point.
  Jacobian jacobian_at(const Joints& q, const Pose& T_flange_point) const;

  /// True when lower - tol <= q <= upper + tol for every joint.
  bool within_limits(const Joints& q, double tol = 1e-9) const;
  Joints clamp_to_limits(const Joints& q, double margin = 0.0) const;
  /// Midpoint of the joint range.
  Joints limits_center() const;
  /// Uniform configuration inside the limits (shrunk by margin).
  Joints random_configuration(Rng& rng, double margin = 0.0) const;

  /// Inverse kinematics for a full 6-DoF pose of `frame`, within the joint limits (shrunk by
  /// options.limit_margin), near `seed`. Three stages, each only when the previous one failed:
  ///  1. damped least squares from `seed` (Levenberg-Marquardt damping growing with the error, a
  ///     joint reaching a limit is fixed there and the step re-solved, the redundancy pulled toward
  ///     the seed in the exact null space): the usual case, a few tens of microseconds;
  ///  2. the closed-form solver (analytic_ik) swept over q7 (the seed's q7, then q7_samples values
  ///     across its range), keeping the solution nearest to the seed;
  ///  3. damped least squares restarts from the limits' centre and random configurations of a
  ///     generator seeded with options.seed.
  /// Returns nullopt when nothing converges; `report` (optional) says which stage solved it or why
  /// it failed, with the best errors reached. Targets whose flange lies beyond the arm's reach are
  /// rejected at once. Deterministic.
  std::optional<Joints> solve_ik(const Pose& target, Frame frame, const Joints& seed,
                                 const IkOptions& options = IkOptions(),
                                 IkReport* report = nullptr) const;

  /// Closed-form IK of the flange for a fixed q7 (the geometric construction of He & Liu, ICCAR
  /// 2021, derived for this DH table): q4 from the shoulder-wrist distance, q6 and q5 from the
  /// direction of the shoulder seen from the wrist, q1..q3 as ZYZ angles of the upper arm. Up to 8
  /// solutions, every angle brought into its joint range by multiples of 2 pi where possible;
  /// solutions outside the limits are dropped. Wrist or shoulder singularities (q6 or q2 = 0)
  /// resolve the free angle with `seed`. Each returned solution reproduces the pose to 1e-9. When
  /// there is none, `miss` (optional) receives how far the nearest candidate missed: the smallest
  /// joint-limit violation (rad) when the geometry had solutions, else 10 + a geometric
  /// infeasibility measure (for ranking q7 values).
  std::vector<Joints> analytic_ik(const Pose& T_world_flange, double q7, const Joints& seed,
                                  double* miss = nullptr) const;

 private:
  RobotDescription description_;
  std::array<Pose, 4> offsets_;  // T_flange_frame per Frame
  double max_reach_ = 0.0;       // bound on |flange - joint-2 origin|
  bool analytic_ok_ = false;     // the DH table has the Panda's structure the closed form assumes

  std::optional<Joints> dls(const Pose& target, const Pose& offset, Joints q, const Joints& rest,
                            const Joints& lo, const Joints& hi, const IkOptions& opt, IkReport& rep,
                            double* best_pos, double* best_rot) const;
};

/// Pose error of `current` toward `target` as a 6-vector [dp; dtheta] in world coordinates: dp the
/// translation difference, dtheta the axis-angle vector of R_target R_current^T.
Eigen::Matrix<double, 6, 1> pose_error(const Pose& current, const Pose& target);

}  // namespace nbvgrasp::robot
