#include "table_contacts.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <stdexcept>

namespace nbvgrasp::backends::ode_internal {

TableContactMesh::TableContactMesh(const std::vector<double>& xyz,
                                   const std::vector<dTriIndex>& corners) {
  if (xyz.size() % 3 != 0 || corners.size() % 3 != 0)
    throw std::invalid_argument("TableContactMesh: vertex and corner arrays must hold triples");
  xyz_.reserve(xyz.size());
  for (double c : xyz) xyz_.push_back(static_cast<double>(static_cast<float>(c)));
  const std::size_t n = xyz.size() / 3;
  corners_.reserve(corners.size());
  for (dTriIndex i : corners) {
    if (static_cast<std::size_t>(i) >= n)
      throw std::invalid_argument("TableContactMesh: corner index outside the vertex array");
    corners_.push_back(static_cast<int>(i));
  }
  // Each vertex once, at its first corner, in corner order (the order ODE reports them in).
  std::vector<char> seen(n, 0);
  for (std::size_t k = 0; k < corners_.size(); ++k) {
    const int vi = corners_[k];
    if (seen[static_cast<std::size_t>(vi)]) continue;
    seen[static_cast<std::size_t>(vi)] = 1;
    order_.push_back({vi, static_cast<int>(k)});
  }
  // Runs of kChunk vertices close together: the entries sorted by Morton code over the mesh's box
  // (collide() sorts what it finds back into corner order), each run with its bounding sphere
  // (mesh frame).
  if (!order_.empty()) {
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::numeric_limits<double>::infinity();
      hi[a] = -lo[a];
    }
    for (const Entry& e : order_)
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], xyz_[3 * static_cast<std::size_t>(e.vertex) + a]);
        hi[a] = std::max(hi[a], xyz_[3 * static_cast<std::size_t>(e.vertex) + a]);
      }
    auto spread = [](std::uint64_t x) {  // 10 bits -> every third bit
      x &= 0x3ff;
      x = (x | (x << 16)) & 0x30000ff;
      x = (x | (x << 8)) & 0x300f00f;
      x = (x | (x << 4)) & 0x30c30c3;
      x = (x | (x << 2)) & 0x9249249;
      return x;
    };
    auto code = [&](const Entry& e) {
      std::uint64_t c = 0;
      for (int a = 0; a < 3; ++a) {
        const double extent = std::max(hi[a] - lo[a], 1e-12);
        const double u = (xyz_[3 * static_cast<std::size_t>(e.vertex) + a] - lo[a]) / extent;
        c |= spread(static_cast<std::uint64_t>(std::clamp(u * 1023.0, 0.0, 1023.0))) << a;
      }
      return c;
    };
    std::vector<std::pair<std::uint64_t, Entry>> keyed;
    for (const Entry& e : order_) keyed.emplace_back(code(e), e);
    std::stable_sort(keyed.begin(), keyed.end(),
                     [](const auto& x, const auto& y) { return x.first < y.first; });
    for (std::size_t i = 0; i < keyed.size(); ++i) order_[i] = keyed[i].second;
  }
  for (std::size_t begin = 0; begin < order_.size(); begin += kChunk) {
    const std::size_t end = std::min(order_.size(), begin + kChunk);
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::numeric_limits<double>::infinity();
      hi[a] = -lo[a];
    }
    for (std::size_t e = begin; e < end; ++e)
      for (int a = 0; a < 3; ++a) {
        const double x = xyz_[3 * static_cast<std::size_t>(order_[e].vertex) + a];
        lo[a] = std::min(lo[a], x);
        hi[a] = std::max(hi[a], x);
      }
    Chunk ch;
    for (int a = 0; a < 3; ++a) ch.center[a] = 0.5 * (lo[a] + hi[a]);
    for (std::size_t e = begin; e < end; ++e) {
      const double* l = &xyz_[3 * static_cast<std::size_t>(order_[e].vertex)];
      const double dx = l[0] - ch.center[0], dy = l[1] - ch.center[1], dz = l[2] - ch.center[2];
      ch.radius = std::max(ch.radius, std::sqrt(dx * dx + dy * dy + dz * dz));
    }
    chunks_.push_back(ch);
  }
}

int TableContactMesh::collide(dGeomID trimesh, dGeomID plane, int max_contacts,
                              dContactGeom* contacts, int skip) const {
  if (max_contacts <= 0) return 0;
  dVector4 p;
  dGeomPlaneGetParams(plane, p);
  // The box holds every vertex: when its lowest corner along the normal is above the plane (with a
  // micrometre of margin for the box's own rounding), no corner can be below it.
  dReal box[6];
  dGeomGetAABB(trimesh, box);
  const double lowest = (p[0] >= 0 ? box[0] : box[1]) * p[0] +
                        (p[1] >= 0 ? box[2] : box[3]) * p[1] + (p[2] >= 0 ? box[4] : box[5]) * p[2];
  if (lowest > p[3] + 1e-6) return 0;
  const dReal* pos = dGeomGetPosition(trimesh);
  const dReal* R = dGeomGetRotation(trimesh);  // 3x4, row-major
  // Every vertex once (at its first corner: its triangle is the contact's side1), run by run; a
  // run whose bounding sphere lies above the plane (margin 1e-9 m plus 1e-9 of its radius, far
  // above rounding) has no vertex below it and is skipped. The vertices below are then put in
  // ODE's order (corner order) and the first max_contacts reported.
  const double normal_length = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
  hits_.clear();
  for (std::size_t ci = 0; ci < chunks_.size(); ++ci) {
    const Chunk& ch = chunks_[ci];
    const double* m = ch.center;
    const double cz = p[0] * (R[0] * m[0] + R[1] * m[1] + R[2] * m[2] + pos[0]) +
                      p[1] * (R[4] * m[0] + R[5] * m[1] + R[6] * m[2] + pos[1]) +
                      p[2] * (R[8] * m[0] + R[9] * m[1] + R[10] * m[2] + pos[2]);
    if (cz - p[3] > ch.radius * normal_length * (1.0 + 1e-9) + 1e-9) continue;
    const std::size_t end = std::min(order_.size(), (ci + 1) * kChunk);
    for (std::size_t e = ci * kChunk; e < end; ++e) {
      const std::size_t vi = static_cast<std::size_t>(order_[e].vertex);
      const int k = order_[e].corner;
      const double* l = &xyz_[3 * vi];
      double w[3];
      // The same operations in the same order as ODE (dMultiply0_331, then the translation, then
      // alpha = p[3] - dot(p, vertex)), so the values are identical.
      w[0] = R[0] * l[0] + R[1] * l[1] + R[2] * l[2];
      w[1] = R[4] * l[0] + R[5] * l[1] + R[6] * l[2];
      w[2] = R[8] * l[0] + R[9] * l[1] + R[10] * l[2];
      w[0] += pos[0];
      w[1] += pos[1];
      w[2] += pos[2];
      const double depth = p[3] - (p[0] * w[0] + p[1] * w[1] + p[2] * w[2]);
      if (!(depth > 0)) continue;
      hits_.push_back({k, {w[0], w[1], w[2]}, depth});
    }
  }
  std::sort(hits_.begin(), hits_.end(),
            [](const Hit& x, const Hit& y) { return x.corner < y.corner; });
  int count = 0;
  for (const Hit& hit : hits_) {
    dContactGeom* c = reinterpret_cast<dContactGeom*>(reinterpret_cast<char*>(contacts) +
                                                      static_cast<std::ptrdiff_t>(count) * skip);
    c->pos[0] = hit.w[0];
    c->pos[1] = hit.w[1];
    c->pos[2] = hit.w[2];
    c->normal[0] = p[0];
    c->normal[1] = p[1];
    c->normal[2] = p[2];
    c->depth = hit.depth;
    c->g1 = trimesh;
    c->g2 = plane;
    c->side1 = hit.corner / 3;  // the triangle
    c->side2 = -1;
    if (++count >= max_contacts) break;
  }
  return count;
}

int TableContactMesh::collide_spread(dGeomID trimesh, dGeomID plane, int max_contacts,
                                     dContactGeom* contacts, int skip) const {
  if (max_contacts <= 0) return 0;
  all_.resize(xyz_.size() / 3 + 1);
  const int n = collide(trimesh, plane, static_cast<int>(all_.size()), all_.data(),
                        static_cast<int>(sizeof(dContactGeom)));
  auto out = [&](int k) {
    return reinterpret_cast<dContactGeom*>(reinterpret_cast<char*>(contacts) +
                                           static_cast<std::ptrdiff_t>(k) * skip);
  };
  if (n <= max_contacts) {
    for (int k = 0; k < n; ++k) *out(k) = all_[static_cast<std::size_t>(k)];
    return n;
  }
  auto dist2 = [&](int a, int b) {
    const dContactGeom &p = all_[static_cast<std::size_t>(a)],
                       &q = all_[static_cast<std::size_t>(b)];
    const double dx = p.pos[0] - q.pos[0], dy = p.pos[1] - q.pos[1], dz = p.pos[2] - q.pos[2];
    return dx * dx + dy * dy + dz * dz;
  };
  int first = 0;
  for (int k = 1; k < n; ++k)
    if (all_[static_cast<std::size_t>(k)].depth > all_[static_cast<std::size_t>(first)].depth)
      first = k;
  std::vector<double> d(static_cast<std::size_t>(n), std::numeric_limits<double>::infinity());
  int last = first;
  *out(0) = all_[static_cast<std::size_t>(first)];
  d[static_cast<std::size_t>(first)] = -1.0;
  for (int count = 1; count < max_contacts; ++count) {
    int next = -1;
    for (int k = 0; k < n; ++k) {
      double& dk = d[static_cast<std::size_t>(k)];
      if (dk < 0.0) continue;  // chosen
      dk = std::min(dk, dist2(k, last));
      if (next < 0 || dk > d[static_cast<std::size_t>(next)]) next = k;
    }
    if (next < 0) return count;
    *out(count) = all_[static_cast<std::size_t>(next)];
    d[static_cast<std::size_t>(next)] = -1.0;
    last = next;
  }
  return max_contacts;
}

}  // namespace nbvgrasp::backends::ode_internal
