#pragma once

#include <limits>

#include <Eigen/Core>

namespace nbvgrasp {

/// Axis-aligned box [min, max] in metres. A default-constructed box is empty (min > max) and grows
/// with extend().
struct Aabb {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d max = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());

  Aabb() = default;
  Aabb(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) : min(lo), max(hi) {}

  bool empty() const { return (min.array() > max.array()).any(); }
  Eigen::Vector3d center() const { return 0.5 * (min + max); }
  Eigen::Vector3d extents() const {
    return empty() ? Eigen::Vector3d::Zero() : Eigen::Vector3d(max - min);
  }
  double volume() const { return empty() ? 0.0 : extents().prod(); }

  /// Closed-interval containment: points on the faces are inside.
  bool contains(const Eigen::Vector3d& p) const {
    return (p.array() >= min.array()).all() && (p.array() <= max.array()).all();
  }
  void extend(const Eigen::Vector3d& p) {
    min = min.cwiseMin(p);
    max = max.cwiseMax(p);
  }
  void extend(const Aabb& other) {
    if (other.empty()) return;
    extend(other.min);
    extend(other.max);
  }
  /// The box grown by `margin` on every side (an empty box stays empty).
  Aabb grown(double margin) const {
    if (empty()) return *this;
    const Eigen::Vector3d m = Eigen::Vector3d::Constant(margin);
    return Aabb(min - m, max + m);
  }
  bool intersects(const Aabb& other) const {
    return !empty() && !other.empty() && (min.array() <= other.max.array()).all() &&
           (other.min.array() <= max.array()).all();
  }

  /// Slab test of the ray origin + t * direction against the box. On a hit returns true and the
  /// entry and exit parameters (t_enter may be negative when the origin is inside).
  bool intersect_ray(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                     double* t_enter, double* t_exit) const;
};

}  // namespace nbvgrasp
