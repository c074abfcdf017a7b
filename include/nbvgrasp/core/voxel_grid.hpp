#pragma once

#include <cstddef>
#include <cstdint>

#include <Eigen/Core>

#include "nbvgrasp/core/aabb.hpp"

namespace nbvgrasp {

using VoxelIndex = Eigen::Vector3i;

/// Inclusive box of voxel indices [lo, hi]. Empty when any lo > hi (the default).
struct VoxelBox {
  VoxelIndex lo = VoxelIndex::Constant(1);
  VoxelIndex hi = VoxelIndex::Constant(0);

  bool empty() const { return (lo.array() > hi.array()).any(); }
  std::int64_t count() const {
    if (empty()) return 0;
    const VoxelIndex d = hi - lo + VoxelIndex::Ones();
    return static_cast<std::int64_t>(d.x()) * d.y() * d.z();
  }
  bool contains(const VoxelIndex& v) const {
    return !empty() && (v.array() >= lo.array()).all() && (v.array() <= hi.array()).all();
  }
  void extend(const VoxelIndex& v) {
    if (empty()) {
      lo = hi = v;
    } else {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
  }
  bool operator==(const VoxelBox& o) const {
    return (empty() && o.empty()) || (lo == o.lo && hi == o.hi);
  }
};

/// Dense regular grid over an axis-aligned box: n voxels per side of a cube of side `size` whose
/// minimum corner is `origin`. Voxel (i, j, k) covers [origin + i*h, origin + (i+1)*h) per axis and
/// its centre is origin + (i + 0.5) h. Linear order is C order over [x][y][z] (z fastest), the
/// order the .npy exports use.
class GridSpec {
 public:
  GridSpec() = default;
  /// Throws InputError when size or resolution is not positive and finite.
  GridSpec(const Eigen::Vector3d& origin, double size, int resolution);

  const Eigen::Vector3d& origin() const { return origin_; }
  double size() const { return size_; }
  int resolution() const { return n_; }
  double voxel_size() const { return voxel_size_; }
  std::size_t voxel_count() const { return static_cast<std::size_t>(n_) * n_ * n_; }
  Aabb bounds() const { return Aabb(origin_, origin_ + Eigen::Vector3d::Constant(size_)); }
  Eigen::Vector3d center() const { return origin_ + Eigen::Vector3d::Constant(0.5 * size_); }

  bool in_bounds(const VoxelIndex& v) const {
    return (v.array() >= 0).all() && (v.array() < n_).all();
  }
  std::size_t linear(const VoxelIndex& v) const {
    return (static_cast<std::size_t>(v.x()) * n_ + v.y()) * n_ + v.z();
  }
  VoxelIndex unlinear(std::size_t i) const {
    const int z = static_cast<int>(i % n_);
    const int y = static_cast<int>((i / n_) % n_);
    const int x = static_cast<int>(i / (static_cast<std::size_t>(n_) * n_));
    return VoxelIndex(x, y, z);
  }
  Eigen::Vector3d voxel_center(const VoxelIndex& v) const {
    return origin_ + (v.cast<double>().array() + 0.5).matrix() * voxel_size_;
  }
  /// Voxel containing p (floor), which may be out of bounds; check with in_bounds().
  VoxelIndex voxel_of(const Eigen::Vector3d& p) const;
  /// Continuous voxel coordinates: 0 at the grid's minimum corner, i + 0.5 at centre i.
  Eigen::Vector3d to_grid(const Eigen::Vector3d& p) const { return (p - origin_) / voxel_size_; }
  /// World-space box covered by an inclusive voxel box.
  Aabb box_bounds(const VoxelBox& box) const;
  /// The whole grid as a voxel box.
  VoxelBox full_box() const;

 private:
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  double size_ = 1.0;
  int n_ = 1;
  double voxel_size_ = 1.0;
};

}  // namespace nbvgrasp
