#pragma once

// Internal to the grasp module: greedy non-maximum suppression shared by the detectors.

#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "nbvgrasp/grasp/grasp.hpp"

namespace nbvgrasp::grasp::detail {

/// Keeps grasps in the given order (best first) unless an already kept one lies within `radius`.
/// accept(g) runs only for grasps no kept grasp suppresses (an expensive final check), so the
/// result equals checking every grasp first and suppressing afterwards.
template <class Accept>
std::vector<Grasp> suppress_non_maxima(const std::vector<Grasp>& sorted, double radius,
                                       Accept&& accept) {
  const double r2 = radius * radius;
  const double cell = std::max(radius, 1e-6);
  constexpr std::int64_t kCellY = std::int64_t{1} << 21, kCellX = kCellY << 21;
  auto key = [cell](const Eigen::Vector3d& p) {
    const auto q = [cell](double x) {
      return static_cast<std::int64_t>(std::floor(x / cell)) + (1 << 20);
    };
    // Sums of multiples, not shifts: the neighbour offsets below are negative (shifting a negative
    // value is undefined before C++20; UBSan flagged it).
    return q(p.x()) * kCellX + q(p.y()) * kCellY + q(p.z());
  };
  std::unordered_map<std::int64_t, std::vector<int>> buckets;
  std::vector<Grasp> out;
  for (const Grasp& g : sorted) {
    const Eigen::Vector3d p = g.position();
    bool suppressed = false;
    const std::int64_t k0 = key(p);
    for (int dx = -1; dx <= 1 && !suppressed; ++dx)
      for (int dy = -1; dy <= 1 && !suppressed; ++dy)
        for (int dz = -1; dz <= 1 && !suppressed; ++dz) {
          auto it = buckets.find(k0 + dx * kCellX + dy * kCellY + dz);
          if (it == buckets.end()) continue;
          for (int idx : it->second)
            if ((out[idx].position() - p).squaredNorm() <= r2) {
              suppressed = true;
              break;
            }
        }
    if (suppressed || !accept(g)) continue;
    buckets[k0].push_back(static_cast<int>(out.size()));
    out.push_back(g);
  }
  return out;
}

}  // namespace nbvgrasp::grasp::detail
