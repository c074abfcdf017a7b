#pragma once

#include <deque>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "nbvgrasp/core/aabb.hpp"
#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/voxel_grid.hpp"
#include "nbvgrasp/grasp/grasp.hpp"
#include "nbvgrasp/perception/semantic_grid.hpp"

namespace nbvgrasp::grasp {

/// World box of the semantic bounding box B_t (GridSpec::box_bounds); empty when B_t is empty, so
/// that no grasp passes the filter before the target has been seen.
Aabb target_region(const GridSpec& grid, const VoxelBox& b_t);

/// Whether the grasp's fingers close on voxels labelled `label`: a voxel within `radius_voxels`
/// (per axis) of one of its planned contacts (position +- width / 2 along the closing axis)
/// carries the label. One contact is enough: the other often lies on the target's unseen side.
/// False for label 0 (unlabelled) and for a negative radius.
bool touches_label(const Grasp& grasp, const perception::SemanticGrid& semantics, int label,
                   int radius_voxels);

/// The grasps for which touches_label() holds (order kept).
std::vector<Grasp> keep_touching_label(const std::vector<Grasp>& grasps,
                                       const perception::SemanticGrid& semantics, int label,
                                       int radius_voxels);

/// Semantic grasp filter, paper eq. 6: g* = argmax q_i over the candidates with q_i > tau_q whose
/// position t_i lies in the target box (B_t for the semantic policy, the given ground-truth box for
/// geometric-bbox). The box test is closed (positions on a face are inside).
class GraspFilter {
 public:
  /// Throws ConfigError when tau_q is outside [0, 1].
  explicit GraspFilter(double quality_threshold);
  explicit GraspFilter(const GraspConfig& config) : GraspFilter(config.quality_threshold) {}

  double quality_threshold() const { return tau_q_; }

  /// The candidates that satisfy eq. 6's constraints, best first (stable for equal qualities).
  std::vector<Grasp> filter(const std::vector<Grasp>& grasps, const Aabb& box) const;
  /// g*: the best of filter(); nullopt when none qualifies.
  std::optional<Grasp> best(const std::vector<Grasp>& grasps, const Aabb& box) const;

 private:
  double tau_q_;
};

/// Stability window T (paper section 2.3, after Breyer et al. 2022): a grasp is executed only after
/// a valid grasp at (nearly) the same place has been found in T policy updates ("ticks").
///
/// Each update() records one tick's valid grasps (the output of GraspFilter::filter). The
/// candidate is the best grasp of the latest tick. Two rules (grasp.stability_rule):
///
/// - `position` (default): a tick supports the candidate when it holds a valid grasp whose
///   position is within `radius` of the candidate's. support() counts supporting ticks back from
///   the latest one (which always supports itself): with `consecutive` (the default) the count
///   stops at the first tick that does not support, otherwise every recorded tick counts.
/// - `quality` (active_grasp's policy.py, best_grasp_prediction_is_stable): a tick supports the
///   candidate when one of its valid grasps lies in the candidate's voxel; the quality kept is the
///   best there. Ready when the last T ticks all support and their mean quality exceeds tau_q.
///
/// The grasp is ready when support() >= T (and, for `quality`, the mean condition holds). A tick
/// without valid grasps has no candidate (not ready) and, when consecutive, breaks every chain.
class StabilityWindow {
 public:
  enum class Rule { kPosition, kQuality };

  /// Position rule. Throws ConfigError when window < 1 or radius is negative or not finite.
  StabilityWindow(int window, double radius_m, bool consecutive = true);
  /// Quality rule on `grid`'s voxels with threshold tau_q for the mean.
  StabilityWindow(int window, const GridSpec& grid, double quality_threshold);
  /// From the config: grasp.stability_rule, stability_window, stability_radius_voxels *
  /// voxel size, stability_consecutive, quality_threshold.
  StabilityWindow(const GraspConfig& config, const GridSpec& grid);
  /// Position rule: T = stability_window, radius = stability_radius_voxels * voxel_size.
  StabilityWindow(const GraspConfig& config, double voxel_size);

  /// Records one tick; returns ready().
  bool update(const std::vector<Grasp>& valid_grasps);
  bool ready() const { return candidate_.has_value() && support_ >= window_ && mean_ok_; }
  /// Supporting ticks of the current candidate (0 when there is none).
  int support() const { return support_; }
  /// Best valid grasp of the latest tick.
  const std::optional<Grasp>& candidate() const { return candidate_; }
  int views() const { return views_; }
  int window() const { return window_; }
  double radius() const { return radius_; }
  bool consecutive() const { return consecutive_; }
  Rule rule() const { return rule_; }
  /// Forgets every tick.
  void reset();

 private:
  void update_quality_rule();

  int window_;
  double radius_ = 0.0;
  bool consecutive_ = true;
  Rule rule_ = Rule::kPosition;
  std::optional<GridSpec> grid_;  ///< quality rule only
  double quality_threshold_ = 0.0;
  int views_ = 0;
  int support_ = 0;
  bool mean_ok_ = true;
  std::optional<Grasp> candidate_;
  /// Valid grasps per tick, newest last: position and quality.
  std::deque<std::vector<std::pair<Eigen::Vector3d, double>>> history_;
};

/// Parses grasp.stability_rule ("position" | "quality"); throws ConfigError otherwise.
StabilityWindow::Rule parse_stability_rule(const std::string& name);
const char* to_string(StabilityWindow::Rule rule);

}  // namespace nbvgrasp::grasp
