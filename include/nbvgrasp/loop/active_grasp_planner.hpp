#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/rng.hpp"
#include "nbvgrasp/core/voxel_grid.hpp"
#include "nbvgrasp/grasp/grasp.hpp"
#include "nbvgrasp/grasp/grasp_filter.hpp"
#include "nbvgrasp/perception/detector.hpp"
#include "nbvgrasp/perception/observation.hpp"
#include "nbvgrasp/perception/semantic_grid.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"
#include "nbvgrasp/planning/policy.hpp"
#include "nbvgrasp/planning/view_sampler.hpp"

namespace nbvgrasp::grasp {
class GraspDetector;
}

namespace nbvgrasp::loop {

/// What fusing one frame did (ActiveGraspPlanner::integrate).
struct FrameResult {
  std::vector<perception::Detection> detections;  ///< of the target class, any confidence
  double detect_ms = 0.0;                         ///< wall-clock of the 2D detector
  double tsdf_ms = 0.0;
  double semantic_ms = 0.0;
};

/// Grasps the arm can execute: given the eq. 6-valid grasps (best first), returns the ones it keeps
/// (best first) and may count what it dropped. Empty function = every grasp is kept (no arm).
using GraspReachability =
    std::function<std::vector<grasp::Grasp>(const std::vector<grasp::Grasp>&)>;

/// What one policy update ("tick", one view) saw and decided.
struct TickResult {
  enum class Decision { kMove, kGrasp, kAbort };
  int tick = 0;                            ///< 1-based; = views so far
  Pose T_world_camera = Pose::Identity();  ///< the (believed) camera pose the tick was taken at
  std::size_t semantic_voxels = 0;         ///< |S_t| of the target class
  VoxelBox b_t;                            ///< B_t of the target class
  int grasp_candidates = 0;                ///< detector output in the box (detect_in)
  int valid_grasps = 0;                    ///< after eq. 6 and the reachability check
  int unreachable_grasps = 0;              ///< eq. 6-valid grasps the reachability check dropped
  int off_target_grasps = 0;               ///< eq. 6-valid grasps touching no target voxel
  std::vector<std::pair<std::string, std::size_t>> grasp_rejections;  ///< detector diagnostics
  double best_quality = 0.0;  ///< best valid grasp quality (0 if none)
  int stability_support = 0;  ///< supporting ticks of the stability candidate
  Decision decision = Decision::kAbort;
  std::string reason;                 ///< for a person: why this decision
  std::optional<grasp::Grasp> grasp;  ///< the grasp to execute (kGrasp)
  /// kMove: position in the candidate list of x_d (the view the camera is driven toward now).
  int target = -1;
  bool replanned = false;  ///< kMove: x_d was chosen anew at this tick
  /// Combined gain per candidate when the policy scored them at this tick (NaN = excluded); empty
  /// when the tick kept its target without scoring (random, or a decision without motion).
  std::vector<double> gains;
  double grasp_ms = 0.0;   ///< grasp detection + filter + reachability + stability
  double policy_ms = 0.0;  ///< information gain / view choice
};

const char* to_string(TickResult::Decision decision);

/// The robot-independent half of the paper's Fig. 2 loop, shared by the simulated trial and by the
/// replay of recorded data: the map (TSDF + semantic grid), the 2D detector, the grasp pipeline
/// (detector, eq. 6 filter, stability window over ticks) and the view policy with its target x_d.
///
/// Frames are fused with integrate(); one policy update is tick(): grasp detection on the current
/// map, eq. 6, the stability window, then grasp (stable, or the single-view baselines' best grasp),
/// abort (view budget, no open candidate, no gain left) or move (x_d = the policy's choice).
///
/// Re-planning rule (DESIGN section 6): the information-gain policies choose x_d anew at every
/// tick; `random` keeps its x_d until the camera has reached it. Candidates within
/// planner.reached_radius of the camera position of any earlier tick are excluded: rear-side gain
/// seen from a pose already observed does not shrink, so without this the argmax could stay on a
/// view the camera sits at. After T ticks exploration also ends when no open candidate has a gain
/// above planner.min_gain (active_grasp's min_gain): the best valid grasp is then executed if
/// there is one, else the trial aborts. With the view budget this ends every trial.
///
/// Deterministic for a given config, target class, seed and sequence of inputs.
class ActiveGraspPlanner {
 public:
  /// Throws ConfigError / NotFoundError for an invalid config or unknown detector, grasp detector
  /// or policy (the built-in ones are registered here).
  ActiveGraspPlanner(const Config& config, std::string target_class, std::uint64_t seed);
  ~ActiveGraspPlanner();
  ActiveGraspPlanner(const ActiveGraspPlanner&) = delete;
  ActiveGraspPlanner& operator=(const ActiveGraspPlanner&) = delete;

  /// The view candidates x_d is chosen from (reachable ones, e.g. ViewSampler::sample).
  void set_candidates(std::vector<planning::ViewCandidate> candidates);
  const std::vector<planning::ViewCandidate>& candidates() const { return candidates_; }
  /// geometric-bbox's ground-truth target box; also the box of the eq. 6 filter when set.
  void set_given_box(const VoxelBox& box) { given_box_ = box; }
  const std::optional<VoxelBox>& given_box() const { return given_box_; }

  /// Runs the 2D detector on the frame and fuses it into the TSDF and the semantic grid (tau_p).
  FrameResult integrate(const perception::Observation& observation);
  /// Fuses a frame whose detections are already known (recorded data, tests).
  FrameResult integrate(const perception::Observation& observation,
                        const std::vector<perception::Detection>& detections);

  /// One policy update at the camera pose `T_world_camera` (fuse its frame first).
  TickResult tick(const Pose& T_world_camera, const GraspReachability& reachable = {});

  /// The current target view x_d (position in candidates()), -1 before the first move.
  int target() const { return target_; }
  int ticks() const { return ticks_; }
  const planning::Policy& policy() const { return *policy_; }
  const std::string& target_class() const { return target_class_; }
  const perception::TsdfVolume& tsdf() const { return tsdf_; }
  const perception::SemanticGrid& semantic() const { return semantic_; }
  const grasp::StabilityWindow& stability() const { return stability_; }
  const Config& config() const { return config_; }

 private:
  bool excluded(const planning::ViewCandidate& c) const;
  void choose_target(const Pose& T_world_camera, TickResult* out);

  Config config_;
  std::string target_class_;
  GridSpec grid_;
  perception::TsdfVolume tsdf_;
  perception::SemanticGrid semantic_;
  grasp::GraspFilter filter_;
  grasp::StabilityWindow stability_;
  Rng policy_rng_;
  std::unique_ptr<perception::Detector> detector_;
  std::unique_ptr<grasp::GraspDetector> grasp_detector_;
  std::unique_ptr<planning::Policy> policy_;
  std::vector<planning::ViewCandidate> candidates_;
  std::optional<VoxelBox> given_box_;
  std::vector<Eigen::Vector3d> tick_positions_;  ///< camera centre at every tick
  std::optional<grasp::Grasp> best_valid_;       ///< best valid grasp of the latest tick
  int target_ = -1;
  int ticks_ = 0;
};

}  // namespace nbvgrasp::loop
