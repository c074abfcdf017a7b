#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nbvgrasp/core/voxel_grid.hpp"
#include "nbvgrasp/eval/ground_truth.hpp"

namespace nbvgrasp::perception {
class TsdfVolume;
class SemanticGrid;
}  // namespace nbvgrasp::perception

namespace nbvgrasp::eval {

/// A map as plain arrays in GridSpec::linear order over the ground truth's grid (what TsdfVolume
/// and SemanticGrid hold and what their .npy exports contain).
struct MapArrays {
  const std::vector<float>* tsdf = nullptr;     ///< normalised to [-1, 1], positive = free side
  const std::vector<float>* weights = nullptr;  ///< > 0 = observed
  double truncation = 0.0;                      ///< m: tsdf * truncation is a distance
  /// Semantic labels (0 = unlabelled); null when the map has no semantics.
  const std::vector<std::int32_t>* labels = nullptr;
  /// The target's label id: S_t = voxels carrying it. 0 = every non-zero label counts.
  std::int32_t target_label = 0;
};

/// Quality of a map against the ground truth of its scene (docs/EVALUATION.md). Counts are voxels;
/// a ratio whose denominator is zero is reported as 0 (the counts tell the cases apart).
struct ReconstructionMetrics {
  // Coverage: a GT surface voxel (|sdf_i| <= voxel diagonal / 2) is covered when observed (weight >
  // 0).
  std::int64_t target_surface_voxels = 0;
  std::int64_t target_surface_observed = 0;
  double target_coverage = 0.0;
  /// All objects' surface voxels (union; the table is not included).
  std::int64_t scene_surface_voxels = 0;
  std::int64_t scene_surface_observed = 0;
  double scene_coverage = 0.0;
  std::int64_t observed_voxels = 0;

  // TSDF error on the observed band: observed voxels with |tsdf| < 1 or |gt sdf| < truncation;
  // error = tsdf * truncation - clamp(gt sdf, -truncation, truncation), in voxels.
  std::int64_t tsdf_error_voxels = 0;
  double tsdf_rmse_voxels = 0.0;
  double tsdf_mean_abs_voxels = 0.0;

  // Occupancy: predicted occupied = observed and tsdf < 0; true occupied = GT label != 0 (objects
  // and the table below z = 0).
  double occupancy_iou = 0.0;           ///< over the whole grid W
  double observed_occupancy_iou = 0.0;  ///< over the observed voxels only

  // Semantics, with a tolerance of one voxel (26-neighbourhood) both ways: precision = labelled
  // voxels within one voxel of a target voxel (occupied by or on the surface of the target) /
  // labelled voxels; recall = target surface voxels within one voxel of a labelled voxel / target
  // surface voxels.
  std::int64_t labelled_voxels = 0;
  double semantic_precision = 0.0;
  double semantic_recall = 0.0;

  // B_t (smallest box of S_t) against the true target box (GroundTruthVolume::object_box).
  VoxelBox box;
  VoxelBox true_box;
  bool box_contains_target = false;               ///< B_t contains the true box
  bool box_contains_target_within_voxel = false;  ///< B_t grown by one voxel contains it
  double box_iou = 0.0;                           ///< |B_t and true| / |B_t or true| in voxels

  /// One JSON object, fixed key order; boxes as {"lo":[x,y,z],"hi":[x,y,z]} or null when empty.
  std::string to_json() const;
};

/// Evaluates a map against the ground truth; `target` is the target's object index in the scene.
/// Throws InputError when the arrays do not match the grid's voxel count, the truncation is not
/// positive or exceeds the ground truth's SDF band, or the target index is out of range.
ReconstructionMetrics evaluate_reconstruction(const GroundTruthVolume& truth, int target,
                                              const MapArrays& map);

/// The same for the perception maps (grids must equal the ground truth's). S_t = the voxels
/// labelled `target_class` in `semantic` (every labelled voxel when target_class is empty);
/// `semantic` may be null.
ReconstructionMetrics evaluate_reconstruction(const GroundTruthVolume& truth, int target,
                                              const perception::TsdfVolume& tsdf,
                                              const perception::SemanticGrid* semantic = nullptr,
                                              const std::string& target_class = "");

}  // namespace nbvgrasp::eval
