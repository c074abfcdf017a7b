#include "candidate_sampler.hpp"

#include <algorithm>
#include <cmath>

#include "nbvgrasp/core/geometry.hpp"

namespace nbvgrasp::grasp::detail {

namespace {

// Unit vectors u, v spanning the plane orthogonal to unit `a`, chosen deterministically.
void plane_basis(const Eigen::Vector3d& a, Eigen::Vector3d* u, Eigen::Vector3d* v) {
  const Eigen::Vector3d ref =
      std::abs(a.z()) < 0.9 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d::UnitX();
  *u = (ref - ref.dot(a) * a).normalized();
  *v = a.cross(*u);
}

}  // namespace

std::vector<SurfacePoint> surface_points(const MapField& f, int b, double min_z) {
  std::vector<SurfacePoint> out;
  const int n = f.resolution();
  const GridSpec& grid = f.grid();
  const double h = grid.voxel_size();
  for (int bx = 0; bx < n; bx += b)
    for (int by = 0; by < n; by += b)
      for (int bz = 0; bz < n; bz += b) {
        bool found = false;
        for (int i = bx; i < std::min(n, bx + b) && !found; ++i)
          for (int j = by; j < std::min(n, by + b) && !found; ++j)
            for (int k = bz; k < std::min(n, bz + b) && !found; ++k) {
              const float v0 = f.raw(i, j, k);
              if (std::isnan(v0)) continue;
              const Eigen::Vector3d c0 = grid.voxel_center(VoxelIndex(i, j, k));
              for (int a = 0; a < 3 && !found; ++a) {
                VoxelIndex nb(i, j, k);
                nb[a] += 1;
                if (nb[a] >= n) continue;
                const float v1 = f.raw(nb.x(), nb.y(), nb.z());
                if (std::isnan(v1) || (v0 > 0.0f) == (v1 > 0.0f)) continue;
                Eigen::Vector3d p = c0;
                p[a] += h * (static_cast<double>(v0) / (static_cast<double>(v0) - v1));
                if (p.z() < min_z) continue;
                const Eigen::Vector3d g = f.gradient_inside(p);
                const double gn = g.norm();
                if (!(gn > 1e-9)) continue;
                out.push_back({p, g / gn});
                found = true;
              }
            }
      }
  return out;
}

// Calls visit(candidate) for every closing line of every surface point (docs/GRASPING.md,
// "Candidates").
template <class Visit>
void generate(const AntipodalOptions& o, const std::vector<SurfacePoint>& points, double h,
              const TiltedApproaches& tilted, Visit&& visit) {
  // Tilted approaches: to surfaces facing up, where a top-down hand meets the neighbours of a
  // pile with its palm and fingers, a tilt lets it come in over the lower side.
  constexpr int kMaxApproaches = 2 + 16;
  const double cos_facing_up = std::cos(deg_to_rad(30.0));
  std::vector<Eigen::Vector3d> tilted_dirs;
  const double t = deg_to_rad(tilted.angle_deg);
  for (int k = 0; k < std::min(tilted.count, kMaxApproaches - 2); ++k) {
    const double phi = 2.0 * M_PI * k / tilted.count;
    tilted_dirs.emplace_back(std::sin(t) * std::cos(phi), std::sin(t) * std::sin(phi),
                             -std::cos(t));
  }
  std::vector<std::pair<double, double>> yaws;  // (cos, sin) of the uniform yaws
  for (int k = 0; k < o.yaw_count; ++k)
    yaws.emplace_back(std::cos(M_PI * k / o.yaw_count), std::sin(M_PI * k / o.yaw_count));
  const double cos_facing = std::cos(M_PI / 4);
  const double cos_duplicate = std::cos(deg_to_rad(10.0));
  for (const SurfacePoint& sp : points) {
    if (sp.n.z() < -0.5) continue;  // faces looking down cannot be approached from above
    Eigen::Vector3d approaches[kMaxApproaches];
    int na = 0;
    if (o.approach_against_normal && -sp.n.z() <= o.max_approach_up) approaches[na++] = -sp.n;
    if (o.approach_top_down) {
      const Eigen::Vector3d down(0, 0, -1);
      if (na == 0 || approaches[0].dot(down) < cos_duplicate) approaches[na++] = down;
    }
    if (sp.n.z() > cos_facing_up)
      for (const Eigen::Vector3d& a : tilted_dirs) approaches[na++] = a;
    for (int ia = 0; ia < na; ++ia) {
      const Eigen::Vector3d& a = approaches[ia];
      Eigen::Vector3d u, v;
      plane_basis(a, &u, &v);
      if (a.dot(-sp.n) >= cos_facing) {
        // The approach faces the surface: push the TCP below it, closing lines at uniform yaws.
        for (double d : o.depths)
          for (const auto& [cs, sn] : yaws) visit(Candidate{sp.p + d * a, a, cs * u + sn * v});
      } else {
        // The approach runs along the surface: close along the normal through the surface point.
        const Eigen::Vector3d nt = sp.n - sp.n.dot(a) * a;
        if (nt.norm() < 1e-6) continue;
        const double psi0 = std::atan2(nt.dot(v), nt.dot(u));
        for (double off : o.tangent_yaw_offsets_deg) {
          const double psi = psi0 + deg_to_rad(off);
          visit(Candidate{sp.p - 0.5 * h * sp.n, a, std::cos(psi) * u + std::sin(psi) * v});
        }
      }
    }
  }
}

std::vector<Candidate> generate_candidates(const AntipodalOptions& o,
                                           const std::vector<SurfacePoint>& points, double h,
                                           const TiltedApproaches& tilted) {
  std::vector<Candidate> out;
  generate(o, points, h, tilted, [&](const Candidate& c) { out.push_back(c); });
  return out;
}

Eigen::Vector3d canonical_closing(const Eigen::Vector3d& y) {
  for (int a = 0; a < 3; ++a)
    if (std::abs(y[a]) > 1e-6) return y[a] > 0 ? y : Eigen::Vector3d(-y);
  return y;
}

}  // namespace nbvgrasp::grasp::detail
