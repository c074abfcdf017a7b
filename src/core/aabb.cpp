#include "nbvgrasp/core/aabb.hpp"

#include <algorithm>
#include <cmath>

namespace nbvgrasp {

bool Aabb::intersect_ray(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                         double* t_enter, double* t_exit) const {
  if (empty()) return false;
  double t0 = -std::numeric_limits<double>::infinity();
  double t1 = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (std::abs(direction[a]) < 1e-300) {
      if (origin[a] < min[a] || origin[a] > max[a]) return false;
      continue;
    }
    const double inv = 1.0 / direction[a];
    double ta = (min[a] - origin[a]) * inv;
    double tb = (max[a] - origin[a]) * inv;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  if (t_enter) *t_enter = t0;
  if (t_exit) *t_exit = t1;
  return true;
}

}  // namespace nbvgrasp
