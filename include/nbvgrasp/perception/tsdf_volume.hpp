#pragma once

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/camera.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/image.hpp"
#include "nbvgrasp/core/triangle_mesh.hpp"
#include "nbvgrasp/core/voxel_grid.hpp"
#include "nbvgrasp/perception/observation.hpp"

namespace nbvgrasp {
struct Config;
}

namespace nbvgrasp::perception {

/// True for a usable depth sample: finite, > 0 and <= max_depth. 0 means "no return".
inline bool valid_depth(float d, double max_depth) {
  return d > 0.0f && d <= static_cast<float>(max_depth);  // false for NaN
}

/// Dense truncated signed distance field over a GridSpec (paper section 2.1, DESIGN section 3).
///
/// Values are normalised to [-1, 1]: tsdf = clamp((depth - z_voxel) / truncation, -1, 1), so
/// positive values lie on the free side (between the camera and the surface) and negative values
/// just behind the surface. Every voxel starts at value 1 with weight 0 ("unobserved"). Each
/// integrated image adds weight 1 to every voxel it updates (Curless & Levoy running average).
/// Voxels farther than `truncation` behind the measured surface are not updated. Storage is C order
/// [x][y][z] (GridSpec::linear).
class TsdfVolume {
 public:
  /// Throws InputError when the truncation distance is not positive and finite.
  TsdfVolume(const GridSpec& grid, double truncation_distance_m);
  /// Grid from config.grid(), truncation = tsdf.truncation_voxels * voxel size (pass
  /// config.tsdf.max_depth to integrate()).
  explicit TsdfVolume(const Config& config);

  const GridSpec& grid() const { return grid_; }
  double truncation() const { return truncation_; }

  /// Voxel-projective integration of one depth image (metres along the optical axis). Each voxel
  /// centre is projected into the image (nearest pixel); invalid samples (0, NaN, negative, >
  /// max_depth) are ignored. Throws InputError when the image size does not match the intrinsics or
  /// the pose is invalid.
  void integrate(const DepthImage& depth, const PinholeIntrinsics& K, const Pose& T_world_camera,
                 double max_depth = 2.0);

  /// integrate(obs.depth, obs.intrinsics, obs.T_world_camera, max_depth).
  void integrate(const Observation& obs, double max_depth = 2.0) {
    integrate(obs.depth, obs.intrinsics, obs.T_world_camera, max_depth);
  }

  /// Normalised TSDF value; 1 where unobserved and outside the grid.
  float value(const VoxelIndex& v) const {
    return grid_.in_bounds(v) ? values_[grid_.linear(v)] : 1.0f;
  }
  /// Integration weight (number of observations); 0 where unobserved and outside the grid.
  float weight(const VoxelIndex& v) const {
    return grid_.in_bounds(v) ? weights_[grid_.linear(v)] : 0.0f;
  }
  bool observed(const VoxelIndex& v) const { return weight(v) > 0.0f; }

  /// Raw storage, index = grid().linear(v).
  const std::vector<float>& values() const { return values_; }
  const std::vector<float>& weights() const { return weights_; }
  std::size_t observed_count() const;

  /// Trilinear interpolation of the normalised value between voxel centres (TrilinearSampler);
  /// nullopt when any of the 8 surrounding centres is unobserved or outside the grid.
  std::optional<double> interpolate(const Eigen::Vector3d& p_world) const;
  /// Gradient (per metre, of the normalised value): central differences at the 8 surrounding
  /// centres (one-sided where a neighbour is unobserved), blended trilinearly
  /// (TrilinearSampler::central_gradient). It points toward the free side, so the normalised
  /// gradient is the outward surface normal. nullopt as interpolate().
  std::optional<Eigen::Vector3d> gradient(const Eigen::Vector3d& p_world) const;

  /// VGN network input, C order [x][y][z]: (tsdf + 1) / 2 in [0.01, 0.99] where the voxel is
  /// observed and |tsdf| < 0.98, 0 elsewhere (unobserved or outside the narrow band).
  std::vector<float> vgn_grid() const;

  /// Zero-level surface through observed voxel centres. Each cube of 8 observed centres is split
  /// into 6 tetrahedra (marching tetrahedra: no ambiguous cases, watertight); vertices on shared
  /// edges are merged. Triangles face the free side (counter-clockwise seen from positive values).
  TriangleMesh extract_surface() const;
  /// Zero crossings of the TSDF along the grid lines between observed neighbouring centres (linear
  /// interpolation): the observed surface as points.
  std::vector<Eigen::Vector3d> surface_points() const;

  /// extract_surface() as a binary PLY. Throws InputError when the file cannot be written.
  void write_surface_ply(const std::string& path) const;
  /// surface_points() as a binary PLY point cloud.
  void write_point_cloud_ply(const std::string& path) const;
  /// <prefix>_tsdf.npy and <prefix>_weight.npy, float32, shape (n, n, n), C order [x][y][z].
  void write_npy(const std::string& prefix) const;
  /// vgn_grid() as float32 .npy of shape (n, n, n).
  void write_vgn_npy(const std::string& path) const;

  /// Back to the unobserved state (value 1, weight 0 everywhere).
  void reset();

 private:
  GridSpec grid_;
  double truncation_;
  std::vector<float> values_;
  std::vector<float> weights_;
};

}  // namespace nbvgrasp::perception
