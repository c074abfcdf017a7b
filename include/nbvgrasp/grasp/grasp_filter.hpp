#pragma once

#include <deque>
#include <optional>
#include <vector>

#include "nbvgrasp/core/aabb.hpp"
#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/voxel_grid.hpp"
#include "nbvgrasp/grasp/grasp.hpp"

namespace nbvgrasp::grasp {

/// World box of the semantic bounding box B_t (GridSpec::box_bounds); empty when B_t is empty, so
/// that no grasp passes the filter before the target has been seen.
Aabb target_region(const GridSpec& grid, const VoxelBox& b_t);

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
/// a valid grasp at (nearly) the same place has been found in T views.
///
/// Rule: each update() records one view's valid grasps (the output of GraspFilter::filter). The
/// candidate is the best grasp of the latest view. A view supports the candidate when it holds a
/// valid grasp whose position is within `radius` of the candidate's. support() counts supporting
/// views back from the latest one (which always supports itself): with `consecutive` (the default)
/// the count stops at the first view that does not support, otherwise every recorded view counts.
/// The grasp is ready when support() >= T. A view without valid grasps has no candidate (not ready)
/// and, when consecutive, breaks every chain; a jump of the best grasp to a place that earlier
/// views did not support starts again from 1.
class StabilityWindow {
 public:
  /// Throws ConfigError when window < 1 or radius is negative or not finite.
  StabilityWindow(int window, double radius_m, bool consecutive = true);
  /// T = stability_window, radius = stability_radius_voxels * voxel_size, consecutive as
  /// configured.
  StabilityWindow(const GraspConfig& config, double voxel_size);

  /// Records one view; returns ready().
  bool update(const std::vector<Grasp>& valid_grasps);
  bool ready() const { return candidate_.has_value() && support_ >= window_; }
  /// Supporting views of the current candidate (0 when there is none).
  int support() const { return support_; }
  /// Best valid grasp of the latest view.
  const std::optional<Grasp>& candidate() const { return candidate_; }
  int views() const { return views_; }
  int window() const { return window_; }
  double radius() const { return radius_; }
  bool consecutive() const { return consecutive_; }
  /// Forgets every view.
  void reset();

 private:
  int window_;
  double radius_;
  bool consecutive_;
  int views_ = 0;
  int support_ = 0;
  std::optional<Grasp> candidate_;
  std::deque<std::vector<Eigen::Vector3d>>
      history_;  ///< valid grasp positions per view, newest last
};

}  // namespace nbvgrasp::grasp
