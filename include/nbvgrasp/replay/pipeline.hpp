#pragma once

// The robot-independent half of the closed loop (paper Fig. 2) on recorded or streamed frames:
// fuse frames into the TSDF and the semantic grid, and at every policy tick detect grasps, filter
// them (eq. 6), update the stability window and decide grasp / abort / move to x_d = argmax G.
// replay and serve both run it; the rules are the simulated trial's (src/sim/trial.cpp), so a
// recorded trial replays to the same decisions.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/rng.hpp"
#include "nbvgrasp/grasp/grasp.hpp"
#include "nbvgrasp/grasp/grasp_detector.hpp"
#include "nbvgrasp/grasp/grasp_filter.hpp"
#include "nbvgrasp/perception/detector.hpp"
#include "nbvgrasp/perception/semantic_grid.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"
#include "nbvgrasp/planning/policy.hpp"
#include "nbvgrasp/planning/view_sampler.hpp"

namespace nbvgrasp::loop {
class ActiveGraspPlanner;
}  // namespace nbvgrasp::loop

namespace nbvgrasp::replay {

/// The map after a fused frame.
struct FrameReport {
  std::size_t observed_voxels = 0;  ///< TSDF voxels with weight > 0
  std::size_t semantic_voxels = 0;  ///< |S_t| over every class
  std::size_t target_voxels = 0;    ///< voxels labelled with the target class
  VoxelBox b_t;                     ///< box of the target class
  int detections = 0;               ///< detections given with the frame (any class)
  int target_detections = 0;        ///< of the target class (what a prompted detector returns)
  int fused_detections = 0;         ///< of those, confidence >= tau_p
  std::uint64_t tsdf_hash = 0;      ///< FNV-1a of the TSDF values and weights (bit identity)
  std::uint64_t semantic_hash = 0;  ///< FNV-1a of the labels and confidences
};

/// One policy update.
struct TickReport {
  int view = 0;                     ///< 1-based tick count (the first view counts as 1)
  int grasp_candidates = 0;         ///< grasp detector output on the map
  std::vector<grasp::Grasp> valid;  ///< eq. 6 (and reachability when given), best first
  int stability_support = 0;
  int stability_window = 0;
  bool stable = false;  ///< the stability window is met
  std::optional<grasp::Grasp> stability_candidate;
  /// Combined gain G per candidate (same order as candidates()) when the policy scored them at
  /// this tick; NaN = excluded (visited before); empty when the tick decided without planning.
  std::vector<double> gains;
  int chosen = -1;                    ///< position in candidates() of x_d; -1 = none
  std::string decision;               ///< "move", "grasp" or "abort: <why>"
  std::optional<grasp::Grasp> grasp;  ///< the grasp to execute when decision == "grasp"
  double grasp_ms = 0.0;              ///< wall clock, not deterministic
  double policy_ms = 0.0;
};

/// The grasps the arm can execute out of the eq. 6-valid ones (best first in, best first out),
/// e.g. IK of pregrasp and grasp from the recorded joints; empty function = every grasp.
using GraspReachability =
    std::function<std::vector<grasp::Grasp>(const std::vector<grasp::Grasp>&)>;

/// Incremental map + decision state of one grasping episode: loop::ActiveGraspPlanner (the
/// simulated trial's own planner, so that a recorded trial replays to its decisions) behind a
/// validation step and reports for replay and serve. Not thread safe.
class Pipeline {
 public:
  /// Throws ConfigError / NotFoundError for invalid configs, policies or grasp detectors.
  Pipeline(const Config& config, std::string target_class, std::uint64_t seed);
  ~Pipeline();

  /// IK-filtered (or given) candidate views.
  void set_candidates(std::vector<planning::ViewCandidate> candidates);
  /// geometric-bbox only: the ground-truth target box.
  void set_given_box(const VoxelBox& box);
  /// Validates the whole frame first (intrinsics, depth size, pose, mask sizes), so that a bad
  /// frame throws InputError without changing the map; then fuses depth into the TSDF and the
  /// target class's detections into the semantic grid.
  FrameReport integrate(const perception::Observation& obs,
                        const std::vector<perception::Detection>& detections);
  /// One policy update on the current map, the camera at `T_world_camera` (where the last frame
  /// was taken).
  TickReport tick(const Pose& T_world_camera, const GraspReachability& reachable = {});

  /// The map statistics without fusing anything.
  FrameReport report() const;
  /// Forgets the map and the episode (candidates and the given box stay).
  void reset();

  const perception::TsdfVolume& tsdf() const;
  const perception::SemanticGrid& semantic() const;
  const std::vector<planning::ViewCandidate>& candidates() const;
  const std::string& target_class() const { return target_class_; }
  const Config& config() const { return config_; }
  int views() const;
  bool single_view() const;

 private:
  Config config_;
  std::string target_class_;
  std::uint64_t seed_;
  std::unique_ptr<loop::ActiveGraspPlanner> planner_;
  std::optional<VoxelBox> given_box_;
};

/// 64-bit FNV-1a of raw bytes (map fingerprints in reports).
std::uint64_t fnv1a(const void* data, std::size_t size,
                    std::uint64_t hash = 14695981039346656037ULL);

/// Candidate views for a recording without a list: the ViewSampler on the configured hemisphere,
/// kept where the Panda model (data/robots/panda.yaml under `data_dir`) reaches them from the
/// initial view's configuration (`ik` = true), or all of them with zero joint vectors.
std::vector<planning::ViewCandidate> sample_candidates(const Config& config, bool ik,
                                                       const std::string& data_dir);

}  // namespace nbvgrasp::replay
