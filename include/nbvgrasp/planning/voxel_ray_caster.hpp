#pragma once

#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/camera.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/voxel_grid.hpp"

namespace nbvgrasp::planning {

/// Exact voxel traversal (Amanatides & Woo 1987) of rays through a GridSpec, and the subsampled
/// pixel grid of a camera whose rays a view casts.
///
/// Conventions: voxel i covers [i h, (i + 1) h) per axis (GridSpec), so a ray running exactly on a
/// boundary plane lies in the voxel above it. A ray that passes exactly through an edge or corner
/// steps all tied axes at once: it visits only voxels whose interior (or lower faces) it crosses,
/// not the neighbours it merely touches. The ray is clipped to the grid box: from outside it starts
/// at the entry point, from inside at its origin; it ends where it leaves the box.
class VoxelRayCaster {
 public:
  /// `stride_px`: one ray every stride_px pixels in u and v (through pixel centres
  /// (stride-1)/2 + k stride); 0 = auto_stride(grid, K, working_distance).
  VoxelRayCaster(const GridSpec& grid, const PinholeIntrinsics& K, int stride_px,
                 double working_distance);

  /// About one ray per voxel at the working distance: max(1, floor(voxel_size * fx / distance)),
  /// the largest stride whose ray spacing at that distance does not exceed a voxel.
  static int auto_stride(const GridSpec& grid, const PinholeIntrinsics& K, double distance);

  const GridSpec& grid() const { return grid_; }
  int stride() const { return stride_; }
  /// Unit ray directions in the camera frame, row-major over the subsampled pixel grid.
  const std::vector<Eigen::Vector3d>& camera_rays() const { return rays_; }
  /// (u, v) pixel of each camera ray.
  const std::vector<Eigen::Vector2d>& ray_pixels() const { return pixels_; }

  /// Traverses the ray origin + t dir (t >= 0) through the grid, calling visit(voxel, linear index)
  /// for each voxel in order; visit returns false to stop. Returns the number of voxels visited.
  /// `dir` need not be normalised but must be non-zero.
  template <class Visit>
  std::int64_t traverse(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                        Visit&& visit) const;

  /// The voxels of one ray, in order (for tests and tools).
  std::vector<VoxelIndex> traverse(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir) const;

 private:
  GridSpec grid_;
  int stride_ = 1;
  std::vector<Eigen::Vector3d> rays_;
  std::vector<Eigen::Vector2d> pixels_;
};

template <class Visit>
std::int64_t VoxelRayCaster::traverse(const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                                      Visit&& visit) const {
  const int n = grid_.resolution();
  const double h = grid_.voxel_size();
  // Work in voxel units: the grid is [0, n]^3.
  const Eigen::Vector3d o = (origin - grid_.origin()) / h;
  const Eigen::Vector3d& d = dir;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  double t0 = 0.0, t1 = kInf;
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) {
      if (o[a] < 0.0 || o[a] >= n) return 0;  // parallel to the slab and outside (upper face open)
      continue;
    }
    double ta = (0.0 - o[a]) / d[a], tb = (n - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (!(t0 < t1)) return 0;
  const Eigen::Vector3d p = o + t0 * d;
  int idx[3], step[3];
  double t_max[3], t_delta[3];
  for (int a = 0; a < 3; ++a) {
    int i = static_cast<int>(std::floor(p[a]));
    // Entry on the upper face (moving down) or rounding at a face: clamp into the grid.
    i = std::min(std::max(i, 0), n - 1);
    // A ray moving down that enters exactly on a voxel's lower face belongs to the voxel below.
    if (d[a] < 0.0 && p[a] == static_cast<double>(i) && t0 > 0.0 && i > 0) --i;
    idx[a] = i;
    if (d[a] > 0.0) {
      step[a] = 1;
      t_delta[a] = 1.0 / d[a];
      t_max[a] = (i + 1 - o[a]) / d[a];
    } else if (d[a] < 0.0) {
      step[a] = -1;
      t_delta[a] = -1.0 / d[a];
      t_max[a] = (i - o[a]) / d[a];
    } else {
      step[a] = 0;
      t_delta[a] = kInf;
      t_max[a] = kInf;
    }
  }
  const std::size_t sx = static_cast<std::size_t>(n) * n, sy = static_cast<std::size_t>(n);
  std::size_t lin = idx[0] * sx + idx[1] * sy + idx[2];
  const std::ptrdiff_t dl[3] = {
      static_cast<std::ptrdiff_t>(step[0]) * static_cast<std::ptrdiff_t>(sx),
      static_cast<std::ptrdiff_t>(step[1]) * static_cast<std::ptrdiff_t>(sy),
      static_cast<std::ptrdiff_t>(step[2])};
  std::int64_t visited = 0;
  // Relative tolerance for ties between axes (edge and corner crossings).
  const double eps = 1e-9 * std::max(1.0, t1);
  while (true) {
    ++visited;
    if (!visit(VoxelIndex(idx[0], idx[1], idx[2]), lin)) return visited;
    const double tm = std::min(t_max[0], std::min(t_max[1], t_max[2]));
    if (tm >= t1) return visited;
    bool out = false;
    for (int a = 0; a < 3; ++a) {
      if (t_max[a] <= tm + eps) {
        idx[a] += step[a];
        lin += dl[a];
        t_max[a] += t_delta[a];
        out = out || idx[a] < 0 || idx[a] >= n;
      }
    }
    if (out) return visited;
  }
}

}  // namespace nbvgrasp::planning
