#include "nbvgrasp/records/grasp_outcome.hpp"

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::records {
namespace {

struct OutcomeName {
  GraspOutcomeType type;
  const char* name;
};
constexpr OutcomeName kOutcomeNames[] = {
    {GraspOutcomeType::kSuccess, "success"},
    {GraspOutcomeType::kMissed, "missed"},
    {GraspOutcomeType::kWrongObject, "wrong-object"},
    {GraspOutcomeType::kSlipped, "slipped"},
    {GraspOutcomeType::kUnreachable, "unreachable"},
    {GraspOutcomeType::kCollision, "collision"},
    {GraspOutcomeType::kPhysicsError, "physics-error"},
};

}  // namespace

const char* to_string(GraspOutcomeType type) {
  for (const auto& n : kOutcomeNames)
    if (n.type == type) return n.name;
  return "unknown";
}

GraspOutcomeType grasp_outcome_from_string(const std::string& name) {
  std::string known;
  for (const auto& n : kOutcomeNames) {
    if (name == n.name) return n.type;
    known += (known.empty() ? "" : ", ") + std::string(n.name);
  }
  throw InputError("unknown grasp outcome '" + name + "'; expected one of: " + known);
}

nlohmann::ordered_json grasp_outcome_json(const GraspOutcome& o) {
  const GraspEvidence& e = o.evidence;
  nlohmann::ordered_json j;
  j["outcome"] = to_string(o.type);
  j["success"] = o.success();
  j["message"] = o.message;
  nlohmann::ordered_json ev;
  ev["phase"] = e.phase;
  ev["target_start_z"] = e.target_start_z;
  ev["target_end_z"] = e.target_end_z;
  ev["target_lift"] = e.target_lift;
  ev["width_after_close"] = e.width_after_close;
  ev["final_width"] = e.final_width;
  ev["target_left_contact"] = e.target_left_contact;
  ev["target_right_contact"] = e.target_right_contact;
  ev["grip_force"] = e.grip_force;
  ev["held_after_close"] = e.held_after_close;
  ev["held_at_end"] = e.held_at_end;
  ev["collision"] = e.collision;
  ev["approach_error"] = e.approach_error;
  ev["slip"] = e.slip;
  ev["max_other_displacement"] = e.max_other_displacement;
  ev["sim_time"] = e.sim_time;
  nlohmann::ordered_json phases = nlohmann::ordered_json::object();
  for (const auto& [name, t] : e.phase_ends) phases[name] = t;
  ev["phase_ends"] = phases;
  j["evidence"] = ev;
  return j;
}

std::string grasp_outcome_to_json(const GraspOutcome& o) { return grasp_outcome_json(o).dump(); }

}  // namespace nbvgrasp::records
