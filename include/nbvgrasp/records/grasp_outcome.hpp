#pragma once

// How a grasp execution ended and what the engine showed: written by GraspExecutor, stored in the
// trial record, read by the report and the engine comparison.

#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace nbvgrasp::records {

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

/// The same object as a JSON value (keys in the order above).
nlohmann::ordered_json grasp_outcome_json(const GraspOutcome& outcome);

}  // namespace nbvgrasp::records
