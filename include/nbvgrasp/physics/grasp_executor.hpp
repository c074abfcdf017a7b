#pragma once

#include <string>
#include <vector>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/physics/physics_backend.hpp"
#include "nbvgrasp/records/grasp_outcome.hpp"

namespace nbvgrasp::robot {
class PandaModel;
}

namespace nbvgrasp::sim {

// The outcome types are part of the trial record (records/grasp_outcome.hpp); the executor and its
// callers name them as sim:: types.
using records::grasp_outcome_from_string;
using records::grasp_outcome_to_json;
using records::GraspEvidence;
using records::GraspOutcome;
using records::GraspOutcomeType;
using records::to_string;

/// Controller settings of the execution beyond ExecutionConfig.
struct GraspExecutorOptions {
  double control_period = 0.01;  ///< s between controller updates (and contact checks)
  double transit_joint_speed =
      1.0;  ///< rad/s peak joint speed of the joint-space move to the pregrasp
  /// m/s, mean speed of the lift (VGN lifts quickly; slip shows during the hold). The lift follows
  /// a cosine time scaling: peak speed pi/2 v, peak acceleration pi^2 v^2 / (2 lift_height).
  double lift_velocity = 0.1;
  double opening_margin = 0.02;       ///< pre-shape opening = min(max width, grasp width + margin)
  double position_tolerance = 0.001;  ///< m: a Cartesian segment ends when the TCP is this close
  double blocked_tolerance = 0.004;   ///< m: an approach ending farther from the grasp was blocked
  double settle_timeout = 1.0;        ///< s allowed beyond a segment's nominal duration
  double close_timeout = 2.0;         ///< s allowed for the fingers to stop
  /// m above the table: the joint-space transit ends at the pregrasp raised to this height (when it
  /// is lower), and a checked straight descent follows. A joint-space move straight to a low
  /// pregrasp sweeps the elbow and wrist through the clutter around the target.
  double transit_height = 0.25;
  double transit_linear_speed = 0.2;  ///< m/s of the Cartesian transit to above the pregrasp
  /// rad/s at most of the reference orientation in Cartesian moves (the controller's cap is 1
  /// rad/s); a move that turns the hand further than its length allows at its speed takes longer.
  double cartesian_angular_speed = 0.5;
  /// m: the Cartesian transit gives way to the joint-space move once the TCP is this far from its
  /// reference (a joint limit holds the controller back and it drives the hand off the line, down
  /// into the clutter).
  double transit_max_deviation = 0.02;
  /// Grasp-data generation (VGN's protocol): skip the transit and descent; the arm is placed at
  /// the pregrasp (teleported, gripper opening) and any contact there is a collision. Trials keep
  /// the default (false): they execute the whole motion.
  bool start_at_pregrasp = false;
  double pregrasp_settle =
      0.1;  ///< s simulated at the pregrasp before the approach (start_at_pregrasp)
};

/// Where GraspExecutor drives the TCP before closing, for one orientation of a grasp: the transit
/// ends at the pregrasp raised to options.transit_height (when lower), the descent ends at the
/// pregrasp (config.pregrasp_distance behind the grasp along its approach). Callers that pre-check
/// reachability (the trial) use the same poses as the executor.
struct GraspApproachPoses {
  Pose transit_end = Pose::Identity();
  Pose pregrasp = Pose::Identity();
};
GraspApproachPoses grasp_approach_poses(
    const Pose& T_world_grasp, const ExecutionConfig& config,
    const GraspExecutorOptions& options = GraspExecutorOptions());

/// The orientations in which a grasp may be executed: the pose as given, then, with
/// ExecutionConfig::try_turned_grasp, the same grasp turned by pi about its approach (the hand is
/// symmetric under that turn but for the camera's side). The executor and the arm's reachability
/// check both take them in this order.
std::vector<Pose> executable_grasp_poses(const Pose& T_world_grasp, const ExecutionConfig& config);

/// Executes a grasp on any PhysicsBackend with a robot (engine-agnostic): IK to the pregrasp
/// (pregrasp_distance behind the grasp along its approach; the grasp turned by pi about its
/// approach is tried too with ExecutionConfig::try_turned_grasp), joint-space move to above the
/// pregrasp (transit_height) while the gripper opens, straight descent to the pregrasp, straight
/// Cartesian approach, close with execution.grasp_force, Cartesian lift by lift_height, hold for
/// hold_time. Every outcome is judged from the engine's state and contacts; nothing is attached or
/// scripted.
class GraspExecutor {
 public:
  GraspExecutor(const robot::PandaModel& model, ExecutionConfig config,
                GraspExecutorOptions options = GraspExecutorOptions());

  /// Runs on the backend's current state (the arm starts wherever it is). `T_world_grasp` is the
  /// grasp frame (VGN: z = approach, y = closing, origin between the pads = the Panda TCP); `width`
  /// the expected opening at the grasp. Engine blow-ups become kPhysicsError, never exceptions; bad
  /// arguments (no robot, target index out of range, invalid pose or width) throw InputError.
  GraspOutcome execute(PhysicsBackend& backend, const Pose& T_world_grasp, double width,
                       int target_index) const;

  const ExecutionConfig& config() const { return config_; }
  const GraspExecutorOptions& options() const { return options_; }

 private:
  const robot::PandaModel& model_;
  ExecutionConfig config_;
  GraspExecutorOptions options_;
};

}  // namespace nbvgrasp::sim
