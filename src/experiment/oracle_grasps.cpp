#include "nbvgrasp/experiment/oracle_grasps.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/core/rng.hpp"

namespace nbvgrasp::sim {
namespace {

// Obstacle surface points are at most this far apart (m): finer than a finger (15 x 17 mm).
constexpr double kObstacleSpacing = 0.005;

struct Triangle {
  Eigen::Vector3d a, b, c, normal;  // world; outward unit normal
  double area = 0.0;
};

std::vector<Triangle> posed_triangles(const TriangleMesh& mesh, const Pose& T) {
  std::vector<Triangle> out;
  out.reserve(mesh.faces.size());
  for (const auto& f : mesh.faces) {
    Triangle t;
    t.a = T * mesh.vertices[f[0]];
    t.b = T * mesh.vertices[f[1]];
    t.c = T * mesh.vertices[f[2]];
    const Eigen::Vector3d n = (t.b - t.a).cross(t.c - t.a);
    t.area = 0.5 * n.norm();
    if (!(t.area > 0.0)) continue;  // degenerate faces carry no surface
    t.normal = n.normalized();
    out.push_back(t);
  }
  return out;
}

// Distance along the unit ray (o, d) to the triangle (Moller-Trumbore), or infinity.
double ray_hit(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Triangle& t) {
  const Eigen::Vector3d e1 = t.b - t.a, e2 = t.c - t.a;
  const Eigen::Vector3d p = d.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-18) return std::numeric_limits<double>::infinity();
  const double inv = 1.0 / det;
  const Eigen::Vector3d s = o - t.a;
  const double u = s.dot(p) * inv;
  if (u < 0.0 || u > 1.0) return std::numeric_limits<double>::infinity();
  const Eigen::Vector3d q = s.cross(e1);
  const double v = d.dot(q) * inv;
  if (v < 0.0 || u + v > 1.0) return std::numeric_limits<double>::infinity();
  const double dist = e2.dot(q) * inv;
  return dist > 0.0 ? dist : std::numeric_limits<double>::infinity();
}

}  // namespace

std::vector<grasp::Grasp> sample_oracle_grasps(const Scene& scene, const ObjectCatalog& catalog,
                                               int target, const OracleGraspOptions& o,
                                               const grasp::HandModel& hand) {
  if (target < 0) target = scene.target_index;
  if (target < 0 || target >= static_cast<int>(scene.objects.size()))
    throw InputError("oracle grasps: scene '" + scene.name + "' has no target object " +
                     std::to_string(target));
  if (o.surface_samples < 1 || o.approaches < 1 || !(o.cone_deg > 0.0 && o.cone_deg < 90.0) ||
      !(o.max_tilt_deg >= 0.0) || !(o.opening_margin >= 0.0) || !(o.approach_distance >= 0.0))
    throw InputError(
        "oracle grasps: need surface_samples >= 1, approaches >= 1, 0 < cone_deg < 90, "
        "max_tilt_deg >= 0, opening_margin >= 0 and approach_distance >= 0");
  const SceneObject& so = scene.objects[target];
  const std::vector<Triangle> tris =
      posed_triangles(catalog.collision_mesh(so.id), so.T_world_object);
  if (tris.empty()) throw InputError("oracle grasps: target '" + so.id + "' has an empty mesh");

  // Obstacle points: every object's collision-mesh vertices and points on its faces at most
  // kObstacleSpacing apart (the target's too: the open hand must not overlap it), so that a large
  // flat face crossing a finger is found although none of its vertices lies inside.
  std::vector<Eigen::Vector3d> points;
  for (const SceneObject& obj : scene.objects) {
    const TriangleMesh& m = catalog.collision_mesh(obj.id);
    for (const auto& v : m.vertices) points.push_back(obj.T_world_object * v);
    for (const auto& f : m.faces) {
      const Eigen::Vector3d &a = m.vertices[f[0]], &b = m.vertices[f[1]], &c = m.vertices[f[2]];
      const double longest = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
      const int k = std::max(1, static_cast<int>(std::ceil(longest / kObstacleSpacing)));
      for (int i = 0; i <= k; ++i)
        for (int j = 0; i + j <= k; ++j) {
          if ((i == 0 && j == 0) || (i == k) || (j == k)) continue;  // the corners are vertices
          const double u = static_cast<double>(i) / k, v = static_cast<double>(j) / k;
          points.push_back(obj.T_world_object * (a + u * (b - a) + v * (c - a)));
        }
      if (k == 1) points.push_back(obj.T_world_object * ((a + b + c) / 3.0));
    }
  }

  std::vector<double> cumulative(tris.size());
  double total = 0.0;
  for (std::size_t i = 0; i < tris.size(); ++i) cumulative[i] = (total += tris[i].area);

  const double cos_cone = std::cos(deg_to_rad(o.cone_deg));
  const double cos_tilt = std::cos(deg_to_rad(std::min(o.max_tilt_deg, 180.0)));
  const double max_width = hand.max_width - 2.0 * o.min_clearance;
  const Eigen::Vector3d down(0, 0, -1);
  Rng rng = make_rng(o.seed, "oracle-grasps");
  std::vector<grasp::Grasp> found;
  for (int s = 0; s < o.surface_samples; ++s) {
    const double r = uniform(rng, 0.0, total);
    const std::size_t fi = std::min<std::size_t>(
        tris.size() - 1,
        std::lower_bound(cumulative.begin(), cumulative.end(), r) - cumulative.begin());
    const Triangle& t = tris[fi];
    double u = uniform(rng), v = uniform(rng);
    if (u + v > 1.0) {
      u = 1.0 - u;
      v = 1.0 - v;
    }
    const Eigen::Vector3d p = t.a + u * (t.b - t.a) + v * (t.c - t.a);
    const Eigen::Vector3d d = -t.normal;  // into the object: the closing line
    // First surface crossing of the ray from just inside p.
    const Eigen::Vector3d origin = p + 1e-6 * d;
    double best = std::numeric_limits<double>::infinity();
    std::size_t hit = tris.size();
    for (std::size_t k = 0; k < tris.size(); ++k) {
      if (k == fi) continue;
      const double h = ray_hit(origin, d, tris[k]);
      if (h < best) {
        best = h;
        hit = k;
      }
    }
    if (hit == tris.size()) continue;
    const double align = tris[hit].normal.dot(d);  // outward normal at the exit along the line
    if (align < cos_cone) continue;                // an entering face (thin wall) or too oblique
    const double width = best + 1e-6;
    if (width < o.min_width || width > max_width) continue;
    const Eigen::Vector3d q = origin + best * d;
    const Eigen::Vector3d center = 0.5 * (p + q);
    const double opening = std::min(hand.max_width, width + 2.0 * o.opening_margin);
    // Hand parts swept back along the approach by approach_distance (the executor's approach).
    std::vector<Aabb> parts = hand.parts(opening);
    for (Aabb& b : parts) b.min.z() -= o.approach_distance;
    // Approach directions perpendicular to the line, starting from the one closest to down.
    Eigen::Vector3d a0 = down - down.dot(d) * d;
    if (a0.norm() < 1e-6) a0 = Eigen::Vector3d::UnitX() - d.x() * d;
    a0.normalize();
    const Eigen::Vector3d a1 = d.cross(a0);
    for (int k = 0; k < o.approaches; ++k) {
      const double phi = 2.0 * M_PI * k / o.approaches;
      const Eigen::Vector3d approach = std::cos(phi) * a0 + std::sin(phi) * a1;
      const double verticality = approach.dot(down);
      if (verticality < cos_tilt - 1e-12) continue;
      for (const double offset : o.tcp_offsets) {
        const Pose G = grasp::grasp_pose(center - offset * approach, approach, d);
        const Pose G_inv = G.inverse();
        bool free = true;
        for (const Aabb& b : parts) {
          for (int c = 0; c < 8 && free; ++c) {
            const Eigen::Vector3d corner((c & 1) ? b.max.x() : b.min.x(),
                                         (c & 2) ? b.max.y() : b.min.y(),
                                         (c & 4) ? b.max.z() : b.min.z());
            if ((G * corner).z() < o.table_clearance) free = false;
          }
          if (!free) break;
        }
        for (std::size_t i = 0; i < points.size() && free; ++i) {
          const Eigen::Vector3d pg = G_inv * points[i];
          for (const Aabb& b : parts)
            if (b.contains(pg)) {
              free = false;
              break;
            }
        }
        if (!free) continue;
        grasp::Grasp g;
        g.pose = G;
        g.width = width;
        const double antipodal = (align - cos_cone) / (1.0 - cos_cone);
        const double top = cos_tilt < 1.0 ? (verticality - cos_tilt) / (1.0 - cos_tilt) : 1.0;
        g.quality = std::clamp(0.5 * (antipodal + top), 0.0, 1.0);
        found.push_back(g);
        break;  // the lowest TCP that is free
      }
    }
  }
  grasp::sort_by_quality(&found);
  const double same_axis = std::cos(deg_to_rad(20.0));
  const double same_approach = std::cos(deg_to_rad(30.0));
  std::vector<grasp::Grasp> out;
  for (const grasp::Grasp& g : found) {
    bool duplicate = false;
    for (const grasp::Grasp& k : out)
      if ((g.position() - k.position()).norm() < o.min_spacing &&
          std::abs(g.closing().dot(k.closing())) > same_axis &&
          g.approach().dot(k.approach()) > same_approach) {
        duplicate = true;
        break;
      }
    if (duplicate) continue;
    out.push_back(g);
    if (o.max_grasps >= 0 && static_cast<int>(out.size()) >= o.max_grasps) break;
  }
  return out;
}

}  // namespace nbvgrasp::sim
