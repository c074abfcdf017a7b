#pragma once

#include <string>
#include <vector>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/sim/physics_backend.hpp"

namespace nbvgrasp::robot {
class PandaModel;
}

namespace nbvgrasp::sim {

/// How a grasp execution ended (DESIGN section 6). Only kSuccess is a success.
enum class GraspOutcomeType {
  kSuccess,  ///< target >= success_height above its start and touching both fingers after the hold
  kMissed,   ///< the fingers closed on nothing (no object touched by both fingers)
  kWrongObject,   ///< the fingers closed on another object, not on the target
  kSlipped,       ///< the target was between the fingers after closing but not held to the end
  kUnreachable,   ///< no IK solution for the pregrasp, grasp or lift pose
  kCollision,     ///< the arm or hand hit the table or an object, or the approach was blocked
  kPhysicsError,  ///< the engine blew up (PhysicsError)
};

const char* to_string(GraspOutcomeType type);
/// Inverse of to_string ("success", "missed", "wrong-object", ...); throws InputError.
GraspOutcomeType grasp_outcome_from_string(const std::string& name);

/// What the engine showed during the execution: the basis of the outcome, for people and reports.
struct GraspEvidence {
  std::string phase;            ///< last phase entered: transit, approach, close, lift, hold, done
  double target_start_z = 0.0;  ///< target object-frame origin height before the execution (m)
  double target_end_z = 0.0;    ///< ... after the hold
  double target_lift = 0.0;     ///< end - start
  double width_after_close = 0.0;    ///< measured finger opening when the fingers stopped (m)
  double final_width = 0.0;          ///< measured finger opening at the end (m)
  bool target_left_contact = false;  ///< target touches the left finger at the end
  bool target_right_contact = false;
  double grip_force = 0.0;                    ///< summed finger-target normal force at the end (N)
  std::vector<std::string> held_after_close;  ///< objects touching both fingers after closing
  std::vector<std::string> held_at_end;       ///< objects touching both fingers at the end
  std::string collision;        ///< "<body> - <body>" of the contact that stopped the execution
  double approach_error = 0.0;  ///< TCP distance to the grasp pose after the approach (m)
  double slip = 0.0;            ///< target displacement relative to the hand during the hold (m)
  double max_other_displacement = 0.0;  ///< largest displacement of a non-target object (m)
  double sim_time = 0.0;                ///< simulated duration of the execution (s)
  /// Simulated time at which each phase entered ended (s from the start), in order.
  std::vector<std::pair<std::string, double>> phase_ends;
};

struct GraspOutcome {
  GraspOutcomeType type = GraspOutcomeType::kMissed;
  std::string message;  ///< one line for a person
  GraspEvidence evidence;
  bool success() const { return type == GraspOutcomeType::kSuccess; }
};

/// JSON object {"outcome", "message", "evidence": {...}} with round-trip numbers.
std::string grasp_outcome_to_json(const GraspOutcome& outcome);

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

/// Executes a grasp on any PhysicsBackend with a robot (engine-agnostic): IK to the pregrasp
/// (pregrasp_distance behind the grasp along its approach, the 180-degree-flipped grasp tried too),
/// joint-space move to above the pregrasp (transit_height) while the gripper opens, straight
/// descent to the pregrasp, straight Cartesian approach, close with execution.grasp_force,
/// Cartesian lift by lift_height, hold for hold_time. Every outcome is judged from the engine's
/// state and contacts; nothing is attached or scripted.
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
