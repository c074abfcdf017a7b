#include "nbvgrasp/physics/grasp_executor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/robot/cartesian_controller.hpp"
#include "nbvgrasp/robot/panda_model.hpp"

namespace nbvgrasp::sim {
namespace {

// Thrown inside one execution to stop it with an outcome.
struct Stop {
  GraspOutcomeType type;
  std::string message;
};

Pose rot_z(double a) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

std::string fmt(double x, int precision = 4) {
  std::ostringstream os;
  os.precision(precision);
  os << x;
  return os.str();
}

// One execution: the backend, the model and what has been observed so far.
class Execution {
 public:
  Execution(const robot::PandaModel& model, const ExecutionConfig& cfg,
            const GraspExecutorOptions& opt, PhysicsBackend& backend, int target)
      : model_(model), cfg_(cfg), opt_(opt), b_(backend), target_(target) {
    T_hand_tcp_ =
        model_.flange_to(robot::Frame::kHand).inverse() * model_.flange_to(robot::Frame::kTcp);
    target_body_ = b_.object_body(target);
    left_ = b_.finger_body(0);
    right_ = b_.finger_body(1);
    for (int i = 0; i < b_.num_objects(); ++i) start_poses_.push_back(b_.object_pose(i));
    t0_ = b_.time();
  }

  GraspOutcome run(const Pose& T_grasp_in, double width);

 private:
  Pose tcp() const { return b_.hand_pose() * T_hand_tcp_; }
  const std::string& name(BodyHandle h) const { return b_.bodies()[h].name; }
  bool is_robot(BodyHandle h) const {
    const BodyKind k = b_.bodies()[h].kind;
    return k == BodyKind::kLink || k == BodyKind::kHand || k == BodyKind::kFinger;
  }
  void advance() {
    b_.step(opt_.control_period);
    ev_.sim_time = b_.time() - t0_;
  }
  // Stops with kCollision when the robot touches the table, or a link/the hand touches anything.
  // `fingers_too`: a finger touching an object is a collision as well (at the pregrasp).
  void check_collisions(bool fingers_too = false) {
    for (const Contact& c : b_.contacts()) {
      const bool ra = is_robot(c.a), rb = is_robot(c.b);
      if (!ra && !rb) continue;
      const BodyHandle robot = ra ? c.a : c.b, other = ra ? c.b : c.a;
      const BodyKind rk = b_.bodies()[robot].kind;
      const bool bad = fingers_too || other == b_.table_body() || rk != BodyKind::kFinger;
      if (!bad) continue;
      ev_.collision = name(robot) + " - " + name(other);
      throw Stop{GraspOutcomeType::kCollision, "collision during " + ev_.phase + ": " +
                                                   ev_.collision + " at t = " + fmt(ev_.sim_time) +
                                                   " s"};
    }
  }
  std::vector<std::string> held_objects() const {
    std::vector<std::string> out;
    const auto l = touching(b_.contacts(), left_);
    const auto r = touching(b_.contacts(), right_);
    for (BodyHandle h : l)
      if (b_.bodies()[h].kind == BodyKind::kObject && std::binary_search(r.begin(), r.end(), h))
        out.push_back(name(h));
    return out;
  }
  bool holds_target() const {
    return in_contact(b_.contacts(), left_, target_body_) &&
           in_contact(b_.contacts(), right_, target_body_);
  }
  void move_joints(const ArmJoints& q_goal, bool check);
  // Straight TCP line to `goal` at average `speed`; `smooth`: cosine time scaling (zero velocity at
  // both ends, peak acceleration pi^2 v^2 / (2 L)) instead of a constant-speed reference. Stops
  // (and holds) once the TCP strays farther than `max_deviation` from the moving reference: the
  // controller, held back by a joint limit, is then driving the hand somewhere else; the caller
  // sees the goal not reached.
  void move_linear(const Pose& goal, double speed, bool check, bool smooth = false,
                   double max_deviation = std::numeric_limits<double>::infinity());
  void hold(double duration) {
    b_.command_joint_positions(b_.joint_positions());
    for (double t = 0; t < duration - 1e-9; t += opt_.control_period) advance();
  }
  void close_gripper();
  std::optional<ArmJoints> ik(const Pose& T, const ArmJoints& seed) const {
    robot::IkOptions o;
    o.seed = 0;
    return model_.solve_ik(T, robot::Frame::kTcp, seed, o);
  }
  void end_phase() { ev_.phase_ends.emplace_back(ev_.phase, b_.time() - t0_); }
  void finish_evidence() {
    ev_.target_end_z = b_.object_pose(target_).translation().z();
    ev_.target_lift = ev_.target_end_z - ev_.target_start_z;
    ev_.final_width = b_.gripper_width();
    ev_.target_left_contact = in_contact(b_.contacts(), left_, target_body_);
    ev_.target_right_contact = in_contact(b_.contacts(), right_, target_body_);
    ev_.grip_force = contact_force(b_.contacts(), left_, target_body_) +
                     contact_force(b_.contacts(), right_, target_body_);
    ev_.held_at_end = held_objects();
    ev_.max_other_displacement = 0.0;
    for (int i = 0; i < b_.num_objects(); ++i)
      if (i != target_)
        ev_.max_other_displacement = std::max(
            ev_.max_other_displacement, translation_distance(b_.object_pose(i), start_poses_[i]));
    ev_.sim_time = b_.time() - t0_;
  }

  const robot::PandaModel& model_;
  const ExecutionConfig& cfg_;
  const GraspExecutorOptions& opt_;
  PhysicsBackend& b_;
  int target_;
  BodyHandle target_body_, left_, right_;
  Pose T_hand_tcp_;
  std::vector<Pose> start_poses_;
  double t0_ = 0.0;
  GraspEvidence ev_;
};

void Execution::move_joints(const ArmJoints& q_goal, bool check) {
  const ArmJoints q_start = b_.joint_positions();
  const double delta = (q_goal - q_start).cwiseAbs().maxCoeff();
  // Cosine time scaling: the peak joint speed is pi/2 * delta / T.
  const double T = std::max(0.2, 0.5 * M_PI * delta / opt_.transit_joint_speed);
  for (double t = opt_.control_period; t < T + 1e-9; t += opt_.control_period) {
    const double s = 0.5 - 0.5 * std::cos(M_PI * std::min(1.0, t / T));
    b_.command_joint_positions(q_start + s * (q_goal - q_start));
    advance();
    if (check) check_collisions();
  }
  b_.command_joint_positions(q_goal);
  for (double t = 0; t < opt_.settle_timeout; t += opt_.control_period) {
    if ((b_.joint_positions() - q_goal).cwiseAbs().maxCoeff() < 1e-3) break;
    advance();
    if (check) check_collisions();
  }
}

void Execution::move_linear(const Pose& goal, double speed, bool check, bool smooth,
                            double max_deviation) {
  robot::CartesianControllerOptions co;
  co.max_linear_speed = 2.0 * speed;
  co.max_angular_speed = 1.0;
  co.linear_gain = 10.0;
  co.angular_gain = 10.0;
  const robot::CartesianVelocityController ctrl(model_, robot::Frame::kTcp, co);
  const Pose start = tcp();
  const Eigen::Vector3d d = goal.translation() - start.translation();
  const double length = d.norm();
  // The reference turns no faster than cartesian_angular_speed: a reference that outruns the
  // controller's angular cap (the transit from a view pose to a turned grasp) leaves the hand
  // swinging behind it, tilted low over the clutter.
  double T = length / speed;
  double v_max = speed;
  const double T_turn = rotation_distance(start, goal) / opt_.cartesian_angular_speed;
  if (T_turn > T) {
    T = T_turn;
    v_max = length / T;
  }
  for (double t = opt_.control_period; t < T + 1e-9; t += opt_.control_period) {
    const double u = std::min(1.0, t / T);
    const double s = smooth ? 0.5 - 0.5 * std::cos(M_PI * u) : u;
    const double v = smooth ? 0.5 * M_PI * v_max * std::sin(M_PI * u) : v_max;
    robot::Twist ff = robot::Twist::Zero();
    if (length > 1e-9) ff.head<3>() = d / length * v;
    Pose ref = interpolate(start, goal, s);
    b_.command_joint_velocities(
        ctrl.joint_velocities(b_.joint_positions(), ref, opt_.control_period, ff));
    advance();
    if (check) check_collisions();
    if (translation_distance(tcp(), ref) > max_deviation) {
      b_.command_joint_positions(b_.joint_positions());
      return;
    }
  }
  for (double t = 0; t < opt_.settle_timeout; t += opt_.control_period) {
    if (translation_distance(tcp(), goal) < opt_.position_tolerance) break;
    b_.command_joint_velocities(
        ctrl.joint_velocities(b_.joint_positions(), goal, opt_.control_period));
    advance();
    if (check) check_collisions();
  }
  b_.command_joint_positions(b_.joint_positions());
}

void Execution::close_gripper() {
  b_.command_joint_positions(b_.joint_positions());
  b_.command_gripper({0.0, cfg_.gripper_speed, cfg_.grasp_force});
  // The fingers have stopped when the width changed by less than 0.5 mm over the last 50 ms
  // (closing freely it changes by 2 x gripper_speed x 50 ms; contact jitter is a fraction of a
  // millimetre).
  const int window = std::max(1, static_cast<int>(std::lround(0.05 / opt_.control_period)));
  std::vector<double> widths{b_.gripper_width()};
  for (double t = 0; t < opt_.close_timeout; t += opt_.control_period) {
    advance();
    widths.push_back(b_.gripper_width());
    const int n = static_cast<int>(widths.size());
    if (n > window && std::abs(widths[n - 1] - widths[n - 1 - window]) < 5e-4) break;
  }
  // Let the grip force build up. An object counts as between the fingers when it touched both in
  // any of these steps: a compliant engine's contact with a lightly squeezed flat face (nanometres
  // deep at 1 N) can be missing from a single step's list.
  std::vector<std::string> held;
  for (int k = 0; k < 10; ++k) {
    advance();
    for (const std::string& n : held_objects())
      if (std::find(held.begin(), held.end(), n) == held.end()) held.push_back(n);
  }
  ev_.width_after_close = b_.gripper_width();
  ev_.held_after_close = held;
}

GraspOutcome Execution::run(const Pose& T_grasp_in, double width) {
  GraspOutcome out;
  ev_.target_start_z = start_poses_[target_].translation().z();
  try {
    // IK for the grasp. With try_turned_grasp, the grasp turned by pi about its approach is tried
    // as well and the one closer to the current configuration is taken (the same grasp but for
    // the camera's side).
    const ArmJoints q_now = b_.joint_positions();
    std::optional<ArmJoints> best_grasp, best_pre, best_lift, best_above;
    Pose T_above = Pose::Identity();
    Pose T_grasp = T_grasp_in;
    double best_cost = 1e300;
    std::string why = "no IK solution for the grasp pose";
    for (const Pose& G : executable_grasp_poses(T_grasp_in, cfg_)) {
      const auto [A, P] = grasp_approach_poses(G, cfg_, opt_);
      Pose L = G;
      L.translation().z() += cfg_.lift_height;
      // Grasp data start at the pregrasp: the transit pose need not be reachable.
      const auto qa = opt_.start_at_pregrasp ? std::optional<ArmJoints>(q_now) : ik(A, q_now);
      if (!qa) {
        why = "no IK solution above the pregrasp pose (transit height)";
        continue;
      }
      const auto qp = ik(P, *qa);
      if (!qp) {
        why = "no IK solution for the pregrasp pose";
        continue;
      }
      const auto qg = ik(G, *qp);
      if (!qg) {
        why = "no IK solution for the grasp pose";
        continue;
      }
      const auto ql = ik(L, *qg);
      if (!ql) {
        why = "no IK solution for the lift pose";
        continue;
      }
      const double cost = (*qa - q_now).cwiseAbs().maxCoeff() + (*qp - *qa).cwiseAbs().maxCoeff() +
                          (*qg - *qp).cwiseAbs().maxCoeff();
      if (cost < best_cost) {
        best_cost = cost;
        best_above = qa;
        T_above = A;
        best_pre = qp;
        best_grasp = qg;
        best_lift = ql;
        T_grasp = G;
      }
    }
    if (!best_pre) throw Stop{GraspOutcomeType::kUnreachable, why};

    Pose T_lift = T_grasp;
    T_lift.translation().z() += cfg_.lift_height;
    const double max_width = model_.description().hand.max_width;

    if (opt_.start_at_pregrasp) {
      // Grasp-data protocol (VGN): the hand appears at the pregrasp, opened; touching anything
      // there already is a failure of the grasp, not of a transit that the label does not judge.
      ev_.phase = "pregrasp";
      b_.set_joint_positions(*best_pre);
      b_.command_gripper({std::min(max_width, width + opt_.opening_margin), 0.1, 20.0});
      for (double t = 0; t < opt_.pregrasp_settle; t += opt_.control_period) {
        advance();
        check_collisions(true);
      }
    } else {
      ev_.phase = "transit";
      b_.command_gripper({std::min(max_width, width + opt_.opening_margin), 0.1, 20.0});
      // Straight in Cartesian space, so the hand stays high above the clutter (a joint-space move
      // between a low view pose and the grasp dips the wrist); the joint move only finishes what
      // the Cartesian controller could not (joint limits on the way): it takes over where the hand
      // strays from the line.
      move_linear(T_above, opt_.transit_linear_speed, true, false, opt_.transit_max_deviation);
      if (translation_distance(tcp(), T_above) > opt_.blocked_tolerance ||
          rotation_distance(tcp(), T_above) > 0.05)
        move_joints(*best_above, true);
      const Pose T_pre = grasp_approach_poses(T_grasp, cfg_, opt_).pregrasp;
      if (translation_distance(T_above, T_pre) > opt_.position_tolerance) {
        end_phase();
        ev_.phase = "descent";
        move_linear(T_pre, cfg_.approach_velocity * 2.0, true);
      }
    }

    end_phase();
    ev_.phase = "approach";
    move_linear(T_grasp, cfg_.approach_velocity, true);
    ev_.approach_error = translation_distance(tcp(), T_grasp);
    if (ev_.approach_error > opt_.blocked_tolerance) {
      std::string touching_fingers;
      for (BodyHandle f : {left_, right_})
        for (BodyHandle h : touching(b_.contacts(), f))
          touching_fingers += (touching_fingers.empty() ? "" : ", ") + name(f) + " - " + name(h);
      ev_.collision = touching_fingers.empty() ? "approach blocked" : touching_fingers;
      throw Stop{GraspOutcomeType::kCollision,
                 "approach blocked " + fmt(ev_.approach_error * 1000, 3) +
                     " mm short of the grasp (" + ev_.collision + ")"};
    }

    end_phase();
    ev_.phase = "close";
    close_gripper();
    if (ev_.held_after_close.empty())
      throw Stop{GraspOutcomeType::kMissed, "the fingers closed to " +
                                                fmt(ev_.width_after_close * 1000, 3) +
                                                " mm without an object between them"};

    end_phase();
    ev_.phase = "lift";
    // Smooth, so that the load on the grip is the object's weight plus a known inertial force
    // (m pi^2 v^2 / (2 L): 0.05 g at 10 cm/s over 10 cm) in every engine, not the response of each
    // engine's arm servo to a velocity step.
    move_linear(T_lift, opt_.lift_velocity, false, true);

    end_phase();
    ev_.phase = "hold";
    const Pose T_hand_target0 = b_.hand_pose().inverse() * b_.object_pose(target_);
    hold(cfg_.hold_time);
    const Pose T_hand_target1 = b_.hand_pose().inverse() * b_.object_pose(target_);
    ev_.slip = translation_distance(T_hand_target0, T_hand_target1);
    end_phase();
    ev_.phase = "done";

    finish_evidence();
    const bool target_held = ev_.target_left_contact && ev_.target_right_contact;
    const std::string& tname = name(target_body_);
    const bool target_grasped = std::find(ev_.held_after_close.begin(), ev_.held_after_close.end(),
                                          tname) != ev_.held_after_close.end();
    if (ev_.target_lift >= cfg_.success_height && target_held) {
      out.type = GraspOutcomeType::kSuccess;
      out.message =
          "target lifted " + fmt(ev_.target_lift * 100, 3) + " cm and held between the fingers";
    } else if (target_grasped) {
      out.type = GraspOutcomeType::kSlipped;
      out.message = "target grasped but " +
                    std::string(target_held ? "lifted only " + fmt(ev_.target_lift * 100, 3) + " cm"
                                            : "lost from the fingers") +
                    " (final width " + fmt(ev_.final_width * 1000, 3) + " mm)";
    } else {
      out.type = GraspOutcomeType::kWrongObject;
      std::string names;
      for (const auto& n : ev_.held_after_close) names += (names.empty() ? "" : ", ") + n;
      out.message = "the fingers closed on " + names + " instead of the target " + tname;
    }
  } catch (const Stop& s) {
    end_phase();
    out.type = s.type;
    out.message = s.message;
    if (b_.healthy()) finish_evidence();
  } catch (const PhysicsError& e) {
    out.type = GraspOutcomeType::kPhysicsError;
    out.message = e.what();
    ev_.sim_time = b_.time() - t0_;
  }
  out.evidence = ev_;
  return out;
}

}  // namespace

std::vector<Pose> executable_grasp_poses(const Pose& T_world_grasp, const ExecutionConfig& config) {
  std::vector<Pose> out{T_world_grasp};
  if (config.try_turned_grasp) out.push_back(T_world_grasp * rot_z(M_PI));
  return out;
}

GraspApproachPoses grasp_approach_poses(const Pose& T_world_grasp, const ExecutionConfig& config,
                                        const GraspExecutorOptions& options) {
  GraspApproachPoses out;
  out.pregrasp = T_world_grasp * Eigen::Translation3d(0, 0, -config.pregrasp_distance);
  out.transit_end = out.pregrasp;
  out.transit_end.translation().z() =
      std::max(out.pregrasp.translation().z(), options.transit_height);
  return out;
}

GraspExecutor::GraspExecutor(const robot::PandaModel& model, ExecutionConfig config,
                             GraspExecutorOptions options)
    : model_(model), config_(config), options_(options) {
  if (!(options_.control_period > 0) || !(options_.transit_joint_speed > 0) ||
      !(options_.lift_velocity > 0))
    throw InputError(
        "GraspExecutor: control_period, transit_joint_speed and lift_velocity must be positive");
}

GraspOutcome GraspExecutor::execute(PhysicsBackend& backend, const Pose& T_world_grasp,
                                    double width, int target_index) const {
  if (!backend.has_robot())
    throw InputError("grasp execution needs a backend built with the robot");
  if (target_index < 0 || target_index >= backend.num_objects())
    throw InputError("grasp execution: target index " + std::to_string(target_index) +
                     " out of range [0, " + std::to_string(backend.num_objects()) + ")");
  if (!is_valid_pose(T_world_grasp)) throw InputError("grasp execution: invalid grasp pose");
  const double max_width = model_.description().hand.max_width;
  if (!std::isfinite(width) || width < 0.0 || width > max_width + 1e-9)
    throw InputError("grasp execution: width " + std::to_string(width) + " outside [0, " +
                     std::to_string(max_width) + "] m");
  if (!backend.healthy())
    throw InputError("grasp execution: the backend is unhealthy: " + backend.health_message());
  Execution run(model_, config_, options_, backend, target_index);
  return run.run(T_world_grasp, width);
}

}  // namespace nbvgrasp::sim
