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

  /// About one ray per voxel at the working distance: max(1, ceil(voxel_size * fx / distance)), the
  /// smallest stride whose ray spacing at that distance is at least a voxel (7 px = 8.2 mm for the
  /// defaults: 7.5 mm voxels, fx = 384.2, R_s = 0.45 m).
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
  // Work in voxel units: the grid is [0, n]^3.
  const Eigen::Vector3d o = (origin - grid_.origin()) / grid_.voxel_size();
  const Eigen::Vector3d& d = dir;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  double t0 = 0.0, t1 = kInf;
  double inv[3];  // 1 / d per axis: one division each, reused for the slabs and the steps
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) {
      if (o[a] < 0.0 || o[a] >= n) return 0;  // parallel to the slab and outside (upper face open)
      inv[a] = kInf;
      continue;
    }
    inv[a] = 1.0 / d[a];
    double ta = -o[a] * inv[a], tb = (n - o[a]) * inv[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (!(t0 < t1)) return 0;
  int idx[3], step[3], remaining[3];
  double t_max[3], t_delta[3];
  for (int a = 0; a < 3; ++a) {
    const double p = o[a] + t0 * d[a];
    int i = static_cast<int>(std::floor(p));
    // Entry on the upper face (moving down) or rounding at a face: clamp into the grid.
    i = std::min(std::max(i, 0), n - 1);
    // A ray moving down that enters exactly on a voxel's lower face belongs to the voxel below.
    if (d[a] < 0.0 && p == static_cast<double>(i) && t0 > 0.0 && i > 0) --i;
    idx[a] = i;
    if (d[a] > 0.0) {
      step[a] = 1;
      t_delta[a] = inv[a];
      t_max[a] = (i + 1 - o[a]) * inv[a];
      remaining[a] = n - 1 - i;
    } else if (d[a] < 0.0) {
      step[a] = -1;
      t_delta[a] = -inv[a];
      t_max[a] = (i - o[a]) * inv[a];
      remaining[a] = i;
    } else {
      step[a] = 0;
      t_delta[a] = kInf;
      t_max[a] = kInf;
      remaining[a] = 3 * n;  // never leaves through this axis
    }
  }
  const std::ptrdiff_t sx = static_cast<std::ptrdiff_t>(n) * n, sy = n;
  std::size_t lin = static_cast<std::size_t>(idx[0] * sx + idx[1] * sy + idx[2]);
  // Named scalars rather than arrays indexed by a run-time axis, so the loop state stays in
  // registers.
  int ix = idx[0], iy = idx[1], iz = idx[2];
  int rx = remaining[0], ry = remaining[1], rz = remaining[2];
  double tx = t_max[0], ty = t_max[1], tz = t_max[2];
  const double dtx = t_delta[0], dty = t_delta[1], dtz = t_delta[2];
  const int sgx = step[0], sgy = step[1], sgz = step[2];
  const std::ptrdiff_t dlx = sgx * sx, dly = sgy * sy, dlz = sgz;
  // Relative tolerance for ties between axes (edge and corner crossings).
  const double eps = 1e-9 * std::max(1.0, t1);
  std::int64_t visited = 0;
  // Leaving the grid is counted in whole voxels (rx, ry, rz), so no floating-point exit test is
  // needed. The common case steps one axis; ties (a boundary edge or corner within eps) take the
  // slow path, which steps every tied axis at once so the ray does not visit the neighbours it only
  // touches.
  while (true) {
    ++visited;
    if (!visit(VoxelIndex(ix, iy, iz), lin)) return visited;
    if (tx < ty && tx < tz) {
      if (!(ty <= tx + eps || tz <= tx + eps)) {
        if (rx-- == 0) return visited;
        ix += sgx;
        lin += dlx;
        tx += dtx;
        continue;
      }
    } else if (ty < tz && ty <= tx) {
      if (!(tx <= ty + eps || tz <= ty + eps)) {
        if (ry-- == 0) return visited;
        iy += sgy;
        lin += dly;
        ty += dty;
        continue;
      }
    } else if (!(tx <= tz + eps || ty <= tz + eps)) {
      if (rz-- == 0) return visited;
      iz += sgz;
      lin += dlz;
      tz += dtz;
      continue;
    }
    // Tie: step every axis within eps of the first boundary.
    const double lim = std::min(tx, std::min(ty, tz)) + eps;
    const bool bx = tx <= lim, by = ty <= lim, bz = tz <= lim;
    if ((bx && rx == 0) || (by && ry == 0) || (bz && rz == 0)) return visited;
    if (bx) {
      --rx;
      ix += sgx;
      lin += dlx;
      tx += dtx;
    }
    if (by) {
      --ry;
      iy += sgy;
      lin += dly;
      ty += dty;
    }
    if (bz) {
      --rz;
      iz += sgz;
      lin += dlz;
      tz += dtz;
    }
  }
}

}  // namespace nbvgrasp::planning
