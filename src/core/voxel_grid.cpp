#include "nbvgrasp/core/voxel_grid.hpp"

#include <cmath>
#include <string>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp {

GridSpec::GridSpec(const Eigen::Vector3d& origin, double size, int resolution)
    : origin_(origin), size_(size), n_(resolution) {
  if (!origin.allFinite()) throw InputError("grid: origin is not finite");
  if (!(std::isfinite(size) && size > 0.0))
    throw InputError("grid: size must be positive, got " + std::to_string(size));
  if (resolution <= 0)
    throw InputError("grid: resolution must be positive, got " + std::to_string(resolution));
  voxel_size_ = size / resolution;
}

VoxelIndex GridSpec::voxel_of(const Eigen::Vector3d& p) const {
  const Eigen::Vector3d g = to_grid(p);
  return VoxelIndex(static_cast<int>(std::floor(g.x())), static_cast<int>(std::floor(g.y())),
                    static_cast<int>(std::floor(g.z())));
}

Aabb GridSpec::box_bounds(const VoxelBox& box) const {
  if (box.empty()) return Aabb();
  return Aabb(origin_ + box.lo.cast<double>() * voxel_size_,
              origin_ + (box.hi + VoxelIndex::Ones()).cast<double>() * voxel_size_);
}

VoxelBox GridSpec::full_box() const {
  VoxelBox b;
  b.lo = VoxelIndex::Zero();
  b.hi = VoxelIndex::Constant(n_ - 1);
  return b;
}

}  // namespace nbvgrasp
