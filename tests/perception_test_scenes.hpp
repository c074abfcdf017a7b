#pragma once

// Exact analytic depth/instance images of spheres, boxes and a table plane for the perception tests
// and benchmarks: per pixel, the ray through the pixel centre is intersected with every shape, so
// the depth is ground truth (no renderer involved).

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/aabb.hpp"
#include "nbvgrasp/core/camera.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/image.hpp"
#include "nbvgrasp/perception/observation.hpp"

namespace nbvgrasp::test {

struct AnalyticShape {
  enum Kind { kSphere, kBox } kind = kSphere;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius = 0.0;                             // sphere
  Eigen::Vector3d half = Eigen::Vector3d::Zero();  // box half extents (axis-aligned)
  std::string class_name = "object";

  /// Signed Euclidean distance, positive outside.
  double signed_distance(const Eigen::Vector3d& p) const {
    if (kind == kSphere) return (p - center).norm() - radius;
    const Eigen::Vector3d q = (p - center).cwiseAbs() - half;
    return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
  }
  /// Nearest positive ray parameter of origin + t * dir, or +inf.
  double intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d) const {
    const double inf = std::numeric_limits<double>::infinity();
    if (kind == kSphere) {
      const Eigen::Vector3d oc = o - center;
      const double a = d.squaredNorm(), b = oc.dot(d), c = oc.squaredNorm() - radius * radius;
      const double disc = b * b - a * c;
      if (disc < 0) return inf;
      const double s = std::sqrt(disc);
      const double t0 = (-b - s) / a, t1 = (-b + s) / a;
      return t0 > 1e-9 ? t0 : (t1 > 1e-9 ? t1 : inf);
    }
    double t_in, t_out;
    if (!Aabb(center - half, center + half).intersect_ray(o, d, &t_in, &t_out)) return inf;
    if (t_in > 1e-9) return t_in;
    return t_out > 1e-9 ? t_out : inf;
  }
};

inline AnalyticShape sphere(const Eigen::Vector3d& c, double r, const std::string& cls = "ball") {
  AnalyticShape s;
  s.kind = AnalyticShape::kSphere;
  s.center = c;
  s.radius = r;
  s.class_name = cls;
  return s;
}

inline AnalyticShape box(const Eigen::Vector3d& c, const Eigen::Vector3d& half,
                         const std::string& cls = "box") {
  AnalyticShape s;
  s.kind = AnalyticShape::kBox;
  s.center = c;
  s.half = half;
  s.class_name = cls;
  return s;
}

/// A scene of shapes, optionally with the table plane z = table_z (seen from above only).
struct AnalyticScene {
  std::vector<AnalyticShape> shapes;
  bool table = false;
  double table_z = 0.0;

  /// Depth (z along the optical axis) and instance labels (0 background, 1 table, 2 + i shape i).
  perception::Observation render(const PinholeIntrinsics& K, const Pose& T_world_camera) const {
    perception::Observation obs;
    obs.intrinsics = K;
    obs.T_world_camera = T_world_camera;
    obs.depth = DepthImage(K.width, K.height, 0.0f);
    obs.instance = InstanceImage(K.width, K.height, 0);
    obs.instance_classes = {"background", "table"};
    for (const auto& s : shapes) obs.instance_classes.push_back(s.class_name);
    const Eigen::Matrix3d R = T_world_camera.linear();
    const Eigen::Vector3d o = T_world_camera.translation();
    for (int v = 0; v < K.height; ++v)
      for (int u = 0; u < K.width; ++u) {
        // Ray with camera z component 1, so the ray parameter is the depth.
        const Eigen::Vector3d d = R * K.ray(u, v);
        double best = std::numeric_limits<double>::infinity();
        int label = 0;
        if (table && std::abs(d.z()) > 1e-12) {
          const double t = (table_z - o.z()) / d.z();
          if (t > 1e-9 && o.z() > table_z) {
            best = t;
            label = 1;
          }
        }
        for (std::size_t i = 0; i < shapes.size(); ++i) {
          const double t = shapes[i].intersect(o, d);
          if (t < best) {
            best = t;
            label = 2 + static_cast<int>(i);
          }
        }
        if (label != 0) {
          obs.depth.at(u, v) = static_cast<float>(best);
          obs.instance.at(u, v) = static_cast<std::uint16_t>(label);
        }
      }
    return obs;
  }
};

/// Views on a sphere of `radius` around `center`: `azimuths` per ring at elevations
/// +-`elevation_deg`, plus the two poles when `poles`.
inline std::vector<Pose> ring_views(const Eigen::Vector3d& center, double radius, int azimuths,
                                    double elevation_deg, bool below, bool poles) {
  std::vector<Pose> views;
  for (int a = 0; a < azimuths; ++a) {
    const double az = 2 * M_PI * (a + 0.5) / azimuths;
    views.push_back(hemisphere_view(center, radius, az, deg_to_rad(elevation_deg)));
    if (below) views.push_back(hemisphere_view(center, radius, az, -deg_to_rad(elevation_deg)));
  }
  if (poles) {
    views.push_back(hemisphere_view(center, radius, 0.0, M_PI / 2));
    views.push_back(hemisphere_view(center, radius, 0.0, -M_PI / 2));
  }
  return views;
}

/// Six views along +-x, +-y, +-z at `radius` from `center`, each looking at the centre (face-on to
/// an axis-aligned box).
inline std::vector<Pose> axis_views(const Eigen::Vector3d& center, double radius) {
  std::vector<Pose> views;
  for (int a = 0; a < 3; ++a)
    for (int s = -1; s <= 1; s += 2) {
      Eigen::Vector3d d = Eigen::Vector3d::Zero();
      d[a] = s * radius;
      views.push_back(look_at(center + d, center,
                              a == 2 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitZ()));
    }
  return views;
}

}  // namespace nbvgrasp::test
