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
#include "nbvgrasp/records/trial_record.hpp"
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
}  // namespace nbvgrasp::sim

namespace nbvgrasp::loop {

// The trial record's types (records/trial_record.hpp), named in the loop that fills them.
using records::TickRecord;
using records::to_string;
using records::trial_result_to_json;
using records::TrialOutcome;
using records::TrialResult;

/// Options of one trial beyond the Config.
struct TrialOptions {
  std::uint64_t seed = 0;  ///< drives the detector, depth noise and random policy
  /// The camera extrinsic the planner believes (e.g. from `calibrate`); nullopt = the true one. The
  /// simulated camera always uses the robot description's true T_hand_camera.
  std::optional<Pose> believed_T_flange_camera;
  std::string record_dir;        ///< non-empty: write per-view images and PLY files there
  double control_period = 0.01;  ///< s between Cartesian controller updates
  double settle_time = 0.3;      ///< s of physics before the first frame (arm held)
  /// Evaluate the map after every view against CGAL ground truth of the settled scene (render
  /// meshes; docs/EVALUATION.md): coverage, TSDF error, semantic precision/recall, B_t vs the true
  /// box. Costs one ground-truth computation per trial plus an evaluation per view (times in
  /// docs/PERFORMANCE.md, "Measurements behind the code").
  bool metrics = false;
  /// Fault injection for tests (docs/RELIABILITY.md): called once with the trial's engine after the
  /// settle, before the first frame; e.g. PhysicsBackend::inject_nan_velocity. Null = nothing.
  std::function<void(sim::PhysicsBackend&)> after_settle;
  /// Shared search trees for `metrics` and the occlusion of hand-made scenes, across trials of one
  /// catalog (optional; thread safe).
  eval::MeshQueryCache* mesh_cache = nullptr;
};

/// The closed loop of the paper's Fig. 2 (DESIGN section 6), as Breyer et al. 2022's controller
/// runs it: two rates. Every control period the Cartesian velocity controller drives the simulated
/// arm toward the current target view x_d (ViewMotion); at planner.rate_hz one policy update
/// ("tick", one view) fuses the frame of the camera where it is now and runs ActiveGraspPlanner::
/// tick (grasp detection, eq. 6, stability, then grasp / abort / re-plan x_d). Frames between
/// ticks are fused at motion.frame_rate. `initial` ticks once without moving; `top` moves to the
/// top view first. The planner sees only rendered images, detections, joint states and the believed
/// extrinsic; ground truth is used by the oracle detector, geometric-bbox's given box (from the
/// settled poses) and the outcome. Physics errors become a record, not an exception; bad inputs
/// (unknown backend/policy/detector, invalid scene) throw.
TrialResult run_trial(const sim::Scene& scene, const ObjectCatalog& catalog,
                      const robot::PandaModel& robot, const Config& config,
                      const TrialOptions& options);

}  // namespace nbvgrasp::loop
