#pragma once

// Internal to the grasp module: sample lattices over grasp-frame boxes (hand parts).

#include <algorithm>
#include <cmath>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/aabb.hpp"

namespace nbvgrasp::grasp::detail {

// Lattice of points covering a grasp-frame box with spacing <= `spacing` per axis, corners
// included, by its axes: point (i, j, k) is (min.x + d.x * i, min.y + d.y * j, min.z + d.z * k);
// n[a] == 0: empty.
struct LatticeBox {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();
  Eigen::Vector3d d = Eigen::Vector3d::Zero();
  int n[3] = {0, 0, 0};
  int size() const { return n[0] * n[1] * n[2]; }
  Eigen::Vector3d point(int i, int j, int k) const {
    return Eigen::Vector3d(min.x() + d.x() * i, min.y() + d.y() * j, min.z() + d.z() * k);
  }
};

inline LatticeBox lattice_box(const Aabb& box, double spacing) {
  LatticeBox b;
  if (box.empty()) return b;
  const Eigen::Vector3d ext = box.extents();
  for (int a = 0; a < 3; ++a)
    b.n[a] = std::max(2, static_cast<int>(std::ceil(ext[a] / spacing - 1e-9)) + 1);
  b.min = box.min;
  b.d = Eigen::Vector3d(ext.x() / (b.n[0] - 1), ext.y() / (b.n[1] - 1), ext.z() / (b.n[2] - 1));
  return b;
}

// The points of lattice_box(box, spacing), ordered from the box's highest z (nearest the TCP for
// hand parts behind it) to its lowest, so that collisions near the grasp are found first.
// visit(point) returns false to stop early.
template <class Visit>
void for_each_lattice_point(const Aabb& box, double spacing, Visit&& visit) {
  const LatticeBox b = lattice_box(box, spacing);
  for (int k = b.n[2] - 1; k >= 0; --k)
    for (int i = 0; i < b.n[0]; ++i)
      for (int j = 0; j < b.n[1]; ++j)
        if (!visit(b.point(i, j, k))) return;
}

inline std::vector<Eigen::Vector3d> box_lattice(const Aabb& box, double spacing) {
  std::vector<Eigen::Vector3d> pts;
  for_each_lattice_point(box, spacing, [&](const Eigen::Vector3d& p) {
    pts.push_back(p);
    return true;
  });
  return pts;
}

// Lowest world z of a grasp-frame box under rotation R (translation excluded).
inline double box_min_z(const Aabb& box, const Eigen::Matrix3d& R) {
  double z = 0.0;
  for (int a = 0; a < 3; ++a) z += std::min(R(2, a) * box.min[a], R(2, a) * box.max[a]);
  return z;
}

}  // namespace nbvgrasp::grasp::detail
