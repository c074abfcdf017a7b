#include "pad_contacts.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>

#include <Eigen/Geometry>

namespace nbvgrasp::backends::ode_internal {
namespace {

// Pad edge points are at most this far apart (m): finer than the pads' 15-18 mm sides, so that an
// edge lying across a curved object touches it at a sample within a few micrometres of the
// smooth contact.
constexpr double kEdgeSpacing = 0.003;
// Pad points deeper than this inside the object are left to the vertex contacts: the nearest
// object face of a deep point may be on the object's far side.
constexpr double kMaxEdgeDepth = 0.005;
// A vertex is smooth when every adjacent face normal lies within this angle of its vertex normal
// (a scanned fruit: a few degrees; a box corner: 55 degrees).
constexpr double kSmoothAngleDeg = 25.0;
// Culling tests that skip work only where the exact test gives the same answer: relative margin on
// squared distances, and an absolute one (m) on distances to a pad edge. Rounding errors are below
// 1e-15 relative on these centimetre distances.
constexpr double kCullMargin = 1e-9;
constexpr double kEdgeCullMargin = 1e-9;
constexpr double kAbsCullMargin = 1e-12;
// The vertex and face lists of a pad position serve every pad centre within this distance (m, in
// the mesh frame, less a micrometre), so they are rebuilt only when the pad has moved that far
// relative to the object.
constexpr double kNearbySlack = 0.003;

// Closest point of triangle abc to p (Ericson, Real-Time Collision Detection 5.1.5); `interior`
// tells whether it lies inside the face (not on an edge or a corner).
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                                    bool* interior) {
  *interior = false;
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  *interior = true;
  return a + ab * (vb * denom) + ac * (vc * denom);
}

Eigen::Matrix3d rotation(const dReal* R) {  // ODE 3x4 row-major
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = R[4 * r + c];
  return m;
}

}  // namespace

PadContactMesh::PadContactMesh(const std::vector<double>& xyz,
                               const std::vector<dTriIndex>& corners) {
  if (xyz.size() % 3 != 0 || corners.size() % 3 != 0)
    throw std::invalid_argument("PadContactMesh: vertex and corner arrays must hold triples");
  const std::size_t n = xyz.size() / 3;
  for (std::size_t i = 0; i < n; ++i)
    vertices_.emplace_back(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const auto& v : vertices_) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  center_ = n ? Eigen::Vector3d(0.5 * (lo + hi)) : Eigen::Vector3d::Zero();
  for (const auto& v : vertices_) radius_ = std::max(radius_, (v - center_).norm());
  for (std::size_t k = 0; k + 2 < corners.size(); k += 3) {
    std::array<int, 3> f;
    for (int j = 0; j < 3; ++j) {
      if (static_cast<std::size_t>(corners[k + j]) >= n)
        throw std::invalid_argument("PadContactMesh: corner index outside the vertex array");
      f[j] = static_cast<int>(corners[k + j]);
    }
    const Eigen::Vector3d &a = vertices_[f[0]], &b = vertices_[f[1]], &c = vertices_[f[2]];
    const Eigen::Vector3d nrm = (b - a).cross(c - a);
    if (!(nrm.norm() > 0.0)) continue;  // degenerate: no surface, no normal
    faces_.push_back(f);
    normals_.push_back(nrm.normalized());
    const Eigen::Vector3d m = (a + b + c) / 3.0;
    centers_.push_back(m);
    radii_.push_back(std::max({(a - m).norm(), (b - m).norm(), (c - m).norm()}));
  }
  vertex_normals_.assign(n, Eigen::Vector3d::Zero());
  for (std::size_t f = 0; f < faces_.size(); ++f) {
    const auto& fv = faces_[f];
    const double area2 =
        (vertices_[fv[1]] - vertices_[fv[0]]).cross(vertices_[fv[2]] - vertices_[fv[0]]).norm();
    for (int j = 0; j < 3; ++j) vertex_normals_[fv[j]] += area2 * normals_[f];
  }
  for (auto& vn : vertex_normals_)
    if (vn.norm() > 0.0) vn.normalize();
  smooth_.assign(n, 1);
  const double cos_smooth = std::cos(kSmoothAngleDeg * M_PI / 180.0);
  for (std::size_t f = 0; f < faces_.size(); ++f)
    for (int j = 0; j < 3; ++j)
      if (normals_[f].dot(vertex_normals_[faces_[f][j]]) < cos_smooth) smooth_[faces_[f][j]] = 0;
}

const PadContactMesh::Nearby& PadContactMesh::nearby_lists(const Eigen::Vector3d& center,
                                                           double h_norm) const {
  ++clock_;
  Nearby* oldest = &nearby_[0];
  for (Nearby& n : nearby_) {
    if (n.h_norm == h_norm && (n.center - center).norm() <= kNearbySlack - 1e-6) {
      n.last_use = clock_;
      return n;
    }
    if (n.last_use < oldest->last_use) oldest = &n;
  }
  // Everything that the vertex and face tests of collide() can accept for a pad centre within
  // kNearbySlack of this one (the same bounds grown by the slack), in index order.
  Nearby& n = *oldest;
  n.center = center;
  n.h_norm = h_norm;
  n.last_use = clock_;
  n.vertices.clear();
  n.faces.clear();
  for (std::size_t i = 0; i < vertices_.size(); ++i)
    if ((vertices_[i] - center).norm() <= h_norm + kNearbySlack)
      n.vertices.push_back(static_cast<int>(i));
  const double reach = h_norm + kMaxEdgeDepth + kNearbySlack;
  for (std::size_t f = 0; f < faces_.size(); ++f)
    if ((centers_[f] - center).norm() <= reach + radii_[f]) n.faces.push_back(static_cast<int>(f));
  return n;
}

int PadContactMesh::collide(dGeomID trimesh, dGeomID box, int max_contacts, dContactGeom* contacts,
                            int skip) const {
  if (max_contacts <= 0) return 0;
  dVector3 lengths;
  dGeomBoxGetLengths(box, lengths);
  const Eigen::Vector3d h(0.5 * lengths[0], 0.5 * lengths[1], 0.5 * lengths[2]);
  const Eigen::Matrix3d Rb = rotation(dGeomGetRotation(box));
  const Eigen::Vector3d pb(dGeomGetPosition(box)[0], dGeomGetPosition(box)[1],
                           dGeomGetPosition(box)[2]);
  const Eigen::Matrix3d Rm = rotation(dGeomGetRotation(trimesh));
  const Eigen::Vector3d pm(dGeomGetPosition(trimesh)[0], dGeomGetPosition(trimesh)[1],
                           dGeomGetPosition(trimesh)[2]);
  // Mesh frame -> box frame.
  const Eigen::Matrix3d R = Rb.transpose() * Rm;
  const Eigen::Vector3d t = Rb.transpose() * (pm - pb);
  const Eigen::Vector3d c_box = R * center_ + t;
  if ((c_box.cwiseAbs() - h).maxCoeff() > radius_) return 0;

  candidates_.clear();
  // Object vertices inside the pad. The pad face a vertex meets is the one its surface faces most
  // directly (the pad face normal most opposite to the vertex normal).
  // The pad centre in the mesh frame: a vertex farther from it than the pad's half diagonal is
  // outside the pad. The test has a margin far above rounding (1e-9 relative), so it only skips
  // vertices that the exact test below rejects too.
  const Eigen::Vector3d box_center_mesh = R.transpose() * (-t);
  const double outside2 = h.squaredNorm() * (1.0 + kCullMargin);
  const Nearby& nearby = nearby_lists(box_center_mesh, h.norm());
  for (const int vi : nearby.vertices) {
    const std::size_t i = static_cast<std::size_t>(vi);
    if ((vertices_[i] - box_center_mesh).squaredNorm() > outside2) continue;
    const Eigen::Vector3d p = R * vertices_[i] + t;
    const Eigen::Vector3d gap = h - p.cwiseAbs();
    if (gap.minCoeff() <= 0.0) continue;
    const Eigen::Vector3d nv = R * vertex_normals_[i];  // box frame
    int axis = 0;
    double facing = -1.0;
    for (int a = 0; a < 3; ++a) {
      const double f = std::abs(nv[a]);
      if (f > facing) {
        facing = f;
        axis = a;
      }
    }
    // The face on the side the vertex normal points away from (the surface faces it).
    Eigen::Vector3d n = Eigen::Vector3d::Zero();
    n[axis] = nv[axis] <= 0 ? 1.0 : -1.0;
    const double depth = h[axis] - n[axis] * p[axis];  // inside that face
    if (smooth_[i]) {
      // Along the surface normal: how far the vertex is inside the pad in that direction, bounded
      // by the face's gap over the obliqueness.
      candidates_.push_back(
          {Rb * p + pb, Rm * (-vertex_normals_[i]), depth / std::max(0.5, facing)});
    } else {
      candidates_.push_back({Rb * p + pb, Rb * n, depth});
    }
  }
  // Pad edge and corner points inside the object: against the nearest object face. Faces that can
  // be nearest to a pad point lie within the pad's bounding sphere grown by kMaxEdgeDepth.
  const double reach = h.norm() + kMaxEdgeDepth;
  near_faces_.clear();
  for (const int fi : nearby.faces) {
    const std::size_t f = static_cast<std::size_t>(fi);
    // Squared distances decide all but the faces within 1e-9 (relative) of the bound; those take
    // the exact test.
    const double dd = (centers_[f] - box_center_mesh).squaredNorm();
    const double bound = reach + radii_[f];
    const double bound2 = bound * bound;
    if (dd > bound2 * (1.0 + kCullMargin)) continue;
    if (dd < bound2 * (1.0 - kCullMargin) ||
        (centers_[f] - box_center_mesh).norm() <= reach + radii_[f])
      near_faces_.push_back(static_cast<int>(f));
  }
  if (!near_faces_.empty()) {
    const int steps[3] = {std::max(1, static_cast<int>(std::ceil(2 * h.x() / kEdgeSpacing))),
                          std::max(1, static_cast<int>(std::ceil(2 * h.y() / kEdgeSpacing))),
                          std::max(1, static_cast<int>(std::ceil(2 * h.z() / kEdgeSpacing)))};
    // The near faces' centres in the pad frame, for the per-edge lists below.
    near_centers_box_.clear();
    for (int f : near_faces_) near_centers_box_.push_back(R * centers_[f] + t);
    auto test_point = [&](const Eigen::Vector3d& p_box) {
      const Eigen::Vector3d q = R.transpose() * (p_box - t);  // mesh frame
      double best = kMaxEdgeDepth;
      int best_face = -1;
      bool best_interior = false;
      Eigen::Vector3d best_point = Eigen::Vector3d::Zero();
      for (int f : edge_faces_) {
        // The bounding-sphere test, decided by the squared distance where that is certain (the
        // margin: 1e-9 relative, far above rounding); the exact test otherwise.
        const double dd = (q - centers_[f]).squaredNorm();
        const double bound = best + radii_[f];
        if (dd > bound * bound * (1.0 + kCullMargin)) continue;
        if ((q - centers_[f]).norm() - radii_[f] >= best) continue;
        bool interior = false;
        const auto& fv = faces_[f];
        // The distance to the face's plane bounds the distance to the face from below: a face
        // farther than best (margins as above, plus 1e-12 m for the closest point's rounding)
        // cannot be nearer.
        if (std::abs((q - vertices_[fv[0]]).dot(normals_[f])) >
            best * (1.0 + kCullMargin) + kAbsCullMargin)
          continue;
        const Eigen::Vector3d c =
            closest_on_triangle(q, vertices_[fv[0]], vertices_[fv[1]], vertices_[fv[2]], &interior);
        if ((q - c).squaredNorm() > best * best * (1.0 + kCullMargin)) continue;
        const double d = (q - c).norm();
        if (d < best) {
          best = d;
          best_face = f;
          best_interior = interior;
          best_point = c;
        }
      }
      if (best_face < 0 || !best_interior) return;
      if ((q - best_point).dot(normals_[best_face]) >= 0.0) return;  // outside the object
      candidates_.push_back({Rb * p_box + pb, Rm * (-normals_[best_face]), best});
    };
    // The 12 edges: along axis a, at the four (+-h_b, +-h_c) of the other two axes; corners once
    // (as the start points of the x edges and their ends).
    for (int a = 0; a < 3; ++a) {
      const int b = (a + 1) % 3, c = (a + 2) % 3;
      for (int sb = -1; sb <= 1; sb += 2)
        for (int sc = -1; sc <= 1; sc += 2) {
          // The near faces (in their order) that can be within kMaxEdgeDepth of a point of this
          // edge; the others fail the bounding-sphere test of every point on it (margin 1e-9 m).
          edge_faces_.clear();
          for (std::size_t j = 0; j < near_faces_.size(); ++j) {
            const Eigen::Vector3d& cb = near_centers_box_[j];
            const double along = std::max(0.0, std::abs(cb[a]) - h[a]);
            const double d2 = along * along + (cb[b] - sb * h[b]) * (cb[b] - sb * h[b]) +
                              (cb[c] - sc * h[c]) * (cb[c] - sc * h[c]);
            const double bound = kMaxEdgeDepth + radii_[near_faces_[j]] + kEdgeCullMargin;
            if (d2 <= bound * bound) edge_faces_.push_back(near_faces_[j]);
          }
          if (edge_faces_.empty()) continue;
          const int first = a == 0 ? 0 : 1, last = a == 0 ? steps[a] : steps[a] - 1;
          for (int k = first; k <= last; ++k) {
            Eigen::Vector3d p;
            p[a] = -h[a] + 2 * h[a] * k / steps[a];
            p[b] = sb * h[b];
            p[c] = sc * h[c];
            test_point(p);
          }
        }
    }
  }
  if (candidates_.empty()) return 0;

  // Deepest first, then farthest from those chosen (ties: deeper, then earlier).
  const int n = static_cast<int>(candidates_.size());
  std::vector<int> chosen;
  if (n <= max_contacts) {
    for (int i = 0; i < n; ++i) chosen.push_back(i);
  } else {
    int first = 0;
    for (int i = 1; i < n; ++i)
      if (candidates_[i].depth > candidates_[first].depth) first = i;
    chosen.push_back(first);
    std::vector<double> dist(n, std::numeric_limits<double>::infinity());
    while (static_cast<int>(chosen.size()) < max_contacts) {
      const Eigen::Vector3d& last = candidates_[chosen.back()].position;
      int next = -1;
      for (int i = 0; i < n; ++i) {
        dist[i] = std::min(dist[i], (candidates_[i].position - last).norm());
        if (dist[i] <= 0.0) continue;
        if (next < 0 || dist[i] > dist[next] + 1e-9 ||
            (std::abs(dist[i] - dist[next]) <= 1e-9 &&
             candidates_[i].depth > candidates_[next].depth))
          next = i;
      }
      if (next < 0) break;
      chosen.push_back(next);
    }
  }
  int count = 0;
  for (int i : chosen) {
    const Candidate& cd = candidates_[i];
    dContactGeom* g = reinterpret_cast<dContactGeom*>(reinterpret_cast<char*>(contacts) +
                                                      static_cast<std::ptrdiff_t>(count) * skip);
    for (int k = 0; k < 3; ++k) {
      g->pos[k] = cd.position[k];
      g->normal[k] = cd.normal[k];
    }
    g->depth = cd.depth;
    g->g1 = trimesh;
    g->g2 = box;
    g->side1 = -1;
    g->side2 = -1;
    ++count;
  }
  return count;
}

}  // namespace nbvgrasp::backends::ode_internal
