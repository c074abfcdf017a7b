#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/voxel_grid.hpp"
#include "nbvgrasp/sim/grasp_executor.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp {
class ObjectCatalog;
namespace robot {
class PandaModel;
}
}  // namespace nbvgrasp

namespace nbvgrasp::eval {
class MeshQueryCache;
}  // namespace nbvgrasp::eval

namespace nbvgrasp::sim {
class PhysicsBackend;

/// How a closed-loop trial ended. Success and the grasp-failure types come from the executed grasp
/// (GraspOutcomeType); kAbort means no grasp was executed within the view budget (paper's AR).
enum class TrialOutcome { kSuccess, kAbort, kGraspFailure, kPhysicsError };

const char* to_string(TrialOutcome outcome);

/// What one viewpoint of a trial saw and decided (one entry per selected viewpoint).
struct ViewRecord {
  int view = 0;                       ///< 1-based; the initial (or top) view is 1
  int candidate = -1;                 ///< ViewCandidate::index that was travelled to (-1 initial, -2 top)
  Pose T_world_camera_planned = Pose::Identity();
  Pose T_world_camera_reached = Pose::Identity();  ///< the engine's camera pose on arrival
  int frames_integrated = 0;          ///< frames fused on the way here plus the arrival frame
  double motion_time = 0.0;           ///< simulated robot time of the motion to this view (s)
  /// How the arm got here: "cartesian" (the velocity controller along the hemisphere arc), or
  /// "joint" (the arc could not be tracked, e.g. a joint at its limit: joint-space move to the view's
  /// IK solution from where tracking was lost), "" for the first view.
  std::string motion_mode;
  int detections = 0;                 ///< target detections in the arrival frame (any confidence)
  std::size_t semantic_voxels = 0;    ///< |S_t| of the target class after this view
  VoxelBox b_t;                       ///< B_t of the target class after this view
  int grasp_candidates = 0;           ///< detector output on arrival
  int valid_grasps = 0;               ///< after the eq. 6 filter and the reachability check
  /// Analytic detector only: closing lines rejected per reason (GraspRejection names), nonzero ones.
  std::vector<std::pair<std::string, std::size_t>> grasp_rejections;
  int unreachable_grasps = 0;         ///< eq. 6-valid grasps dropped because the arm cannot reach them
  double best_quality = 0.0;          ///< best valid grasp quality (0 if none)
  int stability_support = 0;          ///< supporting views of the stability candidate
  std::vector<double> gains;          ///< combined gain per candidate of the decision made here (NaN: visited)
  int chosen = -1;                    ///< position in the candidate list chosen here (-1 = none)
  std::string metrics_json;           ///< TrialOptions::metrics: ReconstructionMetrics::to_json() after this view
  std::string decision;               ///< "move", "grasp", "abort" with the reason
  // Wall-clock compute of this view's stages (ms); not part of the deterministic record.
  double render_ms = 0.0;             ///< simulated sensor: render + depth noise (not planner compute)
  double integrate_ms = 0.0;          ///< detect + TSDF + semantic, all frames of the view
  double detect_ms = 0.0;             ///< of which the 2D detector
  double tsdf_ms = 0.0;               ///< of which the TSDF update
  double semantic_ms = 0.0;           ///< of which the semantic grid update
  double grasp_ms = 0.0;              ///< grasp detection + filter
  double policy_ms = 0.0;             ///< information gain over all candidates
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
  std::string outcome_type;           ///< "success", "abort" or the GraspOutcomeType name
  std::string message;
  int views = 0;                      ///< viewpoints selected, the initial view counting as 1
  double robot_time = 0.0;            ///< simulated time of exploration motion (s)
  double compute_time = 0.0;          ///< planner compute: integration + grasp detection + IG (s, wall)
  double wall_time = 0.0;             ///< the whole trial, physics and rendering included (s, wall)
  double search_time() const { return robot_time + compute_time; }
  bool grasp_executed = false;
  Pose grasp_pose = Pose::Identity();
  double grasp_width = 0.0;
  double grasp_quality = 0.0;
  std::optional<GraspOutcome> grasp_outcome;
  double occlusion = -1.0;
  std::vector<ViewRecord> view_records;
  std::string config_yaml;            ///< every parameter in force
};

/// Options of one trial beyond the Config.
struct TrialOptions {
  std::uint64_t seed = 0;                 ///< drives the detector, depth noise and random policy
  /// The camera extrinsic the planner believes (e.g. from `calibrate`); nullopt = the true one. The
  /// simulated camera always uses the robot description's true T_hand_camera.
  std::optional<Pose> believed_T_flange_camera;
  std::string record_dir;                 ///< non-empty: write per-view images and PLY files there
  double control_period = 0.01;           ///< s between Cartesian controller updates
  double settle_time = 0.3;               ///< s of physics before the first frame (arm held)
  /// Evaluate the map after every view against CGAL ground truth of the settled scene (render meshes;
  /// docs/EVALUATION.md): coverage, TSDF error, semantic precision/recall, B_t vs the true box. Costs
  /// one ground-truth computation per trial (~0.1-0.3 s) plus ~1 ms per view.
  bool metrics = false;
  /// Fault injection for tests (docs/RELIABILITY.md): called once with the trial's engine after the
  /// settle, before the first frame; e.g. PhysicsBackend::inject_nan_velocity. Null = nothing.
  std::function<void(PhysicsBackend&)> after_settle;
  /// Shared search trees for `metrics` and the occlusion of hand-made scenes, across trials of one
  /// catalog (optional; thread safe).
  eval::MeshQueryCache* mesh_cache = nullptr;
};

/// The closed loop of the paper's Fig. 2 (DESIGN section 6): start at the initial view; per view
/// render + detect + integrate, grasp detection + eq. 6 filter + stability window on arrival; execute
/// when ready, otherwise the policy picks the next view and the Cartesian controller drives the
/// simulated arm there along the view hemisphere while frames are fused. The planner sees only
/// rendered images, detections, joint states and the believed extrinsic; ground truth is used by the
/// oracle detector, geometric-bbox's given box and the outcome. Physics errors become a record, not
/// an exception; bad inputs (unknown backend/policy/detector, invalid scene) throw.
TrialResult run_trial(const Scene& scene, const ObjectCatalog& catalog, const robot::PandaModel& robot,
                      const Config& config, const TrialOptions& options);

/// One JSON object (a single line) with a fixed key order. Everything except the "timing" object is a
/// deterministic function of scene, config, backend and seed.
std::string trial_result_to_json(const TrialResult& result);

/// The target's ground-truth box in voxels: the posed render mesh's bounds (geometric-bbox's given box).
VoxelBox ground_truth_target_box(const Scene& scene, const ObjectCatalog& catalog, const GridSpec& grid);

}  // namespace nbvgrasp::sim
