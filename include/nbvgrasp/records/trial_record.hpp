#pragma once

// The record of one closed-loop trial and its JSON schema: run_trial fills a TrialResult, the
// experiment runner writes it as one JSON line (with the experiment's key and sweep values), the
// report and a resumed run read those lines back (results_file.hpp, report.hpp).

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/voxel_grid.hpp"
#include "nbvgrasp/records/grasp_outcome.hpp"

namespace nbvgrasp::records {

/// How a closed-loop trial ended. Success and the grasp-failure types come from the executed grasp
/// (GraspOutcomeType); kAbort means no grasp was executed within the view budget (paper's AR).
enum class TrialOutcome { kSuccess, kAbort, kGraspFailure, kPhysicsError };

const char* to_string(TrialOutcome outcome);

/// What one policy update ("tick" = one view) of a trial saw and decided, and how the camera got
/// there from the previous tick.
struct TickRecord {
  int view = 0;                                 ///< 1-based tick number; the first tick is view 1
  Pose T_world_camera = Pose::Identity();       ///< the believed camera pose the tick was taken at
  Pose T_world_camera_true = Pose::Identity();  ///< the engine's camera pose (sensor) at the tick
  double time = 0.0;          ///< simulated time of the tick since the first tick (s)
  double path_length = 0.0;   ///< camera path travelled since the previous tick (m)
  int frames_integrated = 0;  ///< frames fused since the previous tick, this tick's included
  double motion_time = 0.0;   ///< simulated time of motion since the previous tick (s)
  /// How the arm moved since the previous tick: "cartesian" (the velocity controller along the
  /// hemisphere arc), "joint" (the arc could not be tracked: joint-space move to x_d's IK
  /// solution), "hold" (already at x_d), "" for the first tick.
  std::string motion_mode;
  int detections = 0;               ///< target detections in the tick's frame (any confidence)
  std::size_t semantic_voxels = 0;  ///< |S_t| of the target class after this tick
  VoxelBox b_t;                     ///< B_t of the target class after this tick
  int grasp_candidates = 0;         ///< detector output in the target box (detect_in)
  int valid_grasps = 0;             ///< after the eq. 6 filter and the reachability check
  /// Detector diagnostics (GraspDetector::diagnostics), nonzero ones.
  std::vector<std::pair<std::string, std::size_t>> grasp_rejections;
  int unreachable_grasps = 0;  ///< eq. 6-valid grasps dropped because the arm cannot reach them
  int off_target_grasps = 0;   ///< eq. 6-valid grasps dropped as touching no target voxel
  double best_quality = 0.0;   ///< best valid grasp quality (0 if none)
  int stability_support = 0;   ///< supporting ticks of the stability candidate
  std::vector<double> gains;   ///< combined gain per candidate when scored here (NaN: excluded)
  int target = -1;             ///< x_d after this tick: position in the candidate list (-1: none)
  int target_index = -1;       ///< ViewCandidate::index of x_d (-1: none, -2: the top view)
  Pose T_world_target = Pose::Identity();  ///< x_d's camera pose (when target != -1)
  bool replanned = false;                  ///< x_d was chosen anew at this tick
  std::string
      metrics_json;  ///< TrialOptions::metrics: ReconstructionMetrics::to_json() after this tick
  std::string decision;  ///< "move", "grasp" or "abort", with the reason
  // Wall-clock compute of this tick's stages (ms); not part of the deterministic record.
  double render_ms = 0.0;     ///< simulated sensor: render + depth noise (not planner compute)
  double integrate_ms = 0.0;  ///< detect + TSDF + semantic, all frames since the previous tick
  double detect_ms = 0.0;     ///< of which the 2D detector
  double tsdf_ms = 0.0;       ///< of which the TSDF update
  double semantic_ms = 0.0;   ///< of which the semantic grid update
  double grasp_ms = 0.0;      ///< grasp detection + filter + reachability + stability
  double policy_ms = 0.0;     ///< information gain over all candidates
};

/// One trial's record: everything the experiment runner writes as a JSON line.
struct TrialResult {
  std::string scene;
  std::string target_class;  ///< the prompt: the scene's target class
  std::string target_id;     ///< catalog id of the target object
  std::uint64_t seed = 0;
  std::string backend;
  std::string policy;
  TrialOutcome outcome = TrialOutcome::kAbort;
  std::string outcome_type;  ///< "success", "abort" or the GraspOutcomeType name
  std::string message;
  int views = 0;  ///< ticks (policy updates), the first one counting as 1
  /// Simulated time from the first tick to the grasp/abort decision (s); for `top` the move to the
  /// top view is included.
  double robot_time = 0.0;
  double path_length = 0.0;   ///< camera path travelled while exploring (m)
  double compute_time = 0.0;  ///< planner compute: integration + grasp detection + IG (s, wall)
  double wall_time = 0.0;     ///< the whole trial, physics and rendering included (s, wall)
  double search_time() const { return robot_time + compute_time; }
  bool grasp_executed = false;
  Pose grasp_pose = Pose::Identity();
  double grasp_width = 0.0;
  double grasp_quality = 0.0;
  std::optional<GraspOutcome> grasp_outcome;
  double occlusion = -1.0;
  /// Where the engine settled the target before the first tick (ground truth, for the record).
  Pose T_world_target_settled = Pose::Identity();
  std::optional<VoxelBox> given_box;  ///< geometric-bbox's ground-truth box (from the settled pose)
  std::vector<TickRecord> view_records;  ///< one per tick
  std::string stability_rule;            ///< grasp.stability_rule that ran
  std::string config_yaml;               ///< every parameter in force
};

/// One JSON object (a single line) with a fixed key order. Everything except the "timing" object is
/// a deterministic function of scene, config, backend and seed.
std::string trial_result_to_json(const TrialResult& result);
/// The same record as a JSON value.
nlohmann::ordered_json trial_result_json(const TrialResult& result);

/// {"position": [x, y, z], "quaternion": [x, y, z, w]} (keys sorted, as every nlohmann::json).
nlohmann::json pose_json(const Pose& T);
/// null for an empty box, else {"hi": [i, j, k], "lo": [i, j, k], "voxels": n} (inclusive indices).
nlohmann::json box_json(const VoxelBox& box);

/// One line of an experiment's results file: the experiment name, the trial key and its sweep
/// values, then the trial record's fields.
nlohmann::ordered_json experiment_record(
    const std::string& experiment, const std::string& key,
    const std::vector<std::pair<std::string, std::string>>& sweep,
    const nlohmann::ordered_json& trial);

/// The line of a trial that threw instead of returning a record (outcome "error"): kept so that the
/// failure shows in the report and a rerun does not retry it silently.
struct ErrorRecord {
  std::string scene;
  std::uint64_t seed = 0;
  std::string backend;
  std::string policy;
  std::string message;
  std::string config_yaml;
};
nlohmann::ordered_json error_record(const std::string& experiment, const std::string& key,
                                    const std::vector<std::pair<std::string, std::string>>& sweep,
                                    const ErrorRecord& error);

/// The trial key of a results-file line (a JSON object) written by experiment `experiment`;
/// nullopt when the line has no string "key" or names no or another experiment (resume).
std::optional<std::string> experiment_record_key(const std::string& line,
                                                 const std::string& experiment);

/// A record as one line: the project's dump (invalid UTF-8 replaced, no newline).
std::string dump_record(const nlohmann::ordered_json& record);

}  // namespace nbvgrasp::records
