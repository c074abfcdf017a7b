#include "nbvgrasp/planning/voxel_ray_caster.hpp"

#include <algorithm>
#include <cmath>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::planning {

int VoxelRayCaster::auto_stride(const GridSpec& grid, const PinholeIntrinsics& K, double distance) {
  if (!(distance > 0)) throw InputError("VoxelRayCaster: working distance must be positive");
  return std::max(1, static_cast<int>(std::ceil(grid.voxel_size() * K.fx / distance - 1e-9)));
}

VoxelRayCaster::VoxelRayCaster(const GridSpec& grid, const PinholeIntrinsics& K, int stride_px,
                               double working_distance)
    : grid_(grid) {
  K.validate();
  if (stride_px < 0)
    throw InputError("VoxelRayCaster: ray stride must be >= 0 pixels (0 = automatic)");
  stride_ = stride_px == 0 ? auto_stride(grid, K, working_distance) : stride_px;
  const double first = 0.5 * (stride_ - 1);
  for (double v = first; v <= K.height - 1 + 1e-9; v += stride_)
    for (double u = first; u <= K.width - 1 + 1e-9; u += stride_) {
      rays_.push_back(K.ray(u, v).normalized());
      pixels_.emplace_back(u, v);
    }
}

std::vector<VoxelIndex> VoxelRayCaster::traverse(const Eigen::Vector3d& origin,
                                                 const Eigen::Vector3d& dir) const {
  if (!(dir.norm() > 0) || !dir.allFinite() || !origin.allFinite())
    throw InputError("VoxelRayCaster: ray origin and direction must be finite, direction non-zero");
  std::vector<VoxelIndex> out;
  traverse(origin, dir, [&](const VoxelIndex& v, std::size_t) {
    out.push_back(v);
    return true;
  });
  return out;
}

}  // namespace nbvgrasp::planning
