#include "nbvgrasp/core/triangle_mesh.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>
#include <unordered_map>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp {

Aabb TriangleMesh::bounds() const {
  Aabb box;
  for (const auto& v : vertices) box.extend(v);
  return box;
}

double TriangleMesh::surface_area() const {
  double area = 0.0;
  for (const auto& f : faces)
    area += 0.5 * (vertices[f[1]] - vertices[f[0]]).cross(vertices[f[2]] - vertices[f[0]]).norm();
  return area;
}

double TriangleMesh::signed_volume() const {
  double vol = 0.0;
  for (const auto& f : faces) vol += vertices[f[0]].dot(vertices[f[1]].cross(vertices[f[2]])) / 6.0;
  return vol;
}

TriangleMesh TriangleMesh::transformed(const Pose& T) const {
  TriangleMesh out;
  out.faces = faces;
  out.vertices.reserve(vertices.size());
  for (const auto& v : vertices) out.vertices.push_back(T * v);
  return out;
}

Eigen::Vector3d TriangleMesh::face_normal(std::size_t f) const {
  const auto& t = faces[f];
  const Eigen::Vector3d n =
      (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]);
  const double len = n.norm();
  return len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
}

std::string MeshTopology::describe() const {
  std::ostringstream os;
  auto add = [&](std::size_t n, const char* what) {
    if (n == 0) return;
    if (os.tellp() > 0) os << ", ";
    os << n << " " << what;
  };
  add(boundary_edges, "boundary edges (not closed)");
  add(nonmanifold_edges, "non-manifold edges");
  add(misoriented_edges, "inconsistently oriented edges");
  add(degenerate_faces, "degenerate faces");
  add(invalid_indices, "face indices out of range");
  add(nonfinite_vertices, "non-finite vertices");
  return os.str();
}

MeshTopology analyze_topology(const TriangleMesh& mesh) {
  MeshTopology t;
  const int nv = static_cast<int>(mesh.vertices.size());
  for (const auto& v : mesh.vertices)
    if (!v.allFinite()) ++t.nonfinite_vertices;
  // Directed edge counts keyed by (min, max) with the orientation of each use.
  struct EdgeUse {
    int forward = 0;   // traversed min -> max
    int backward = 0;  // traversed max -> min
  };
  std::unordered_map<std::uint64_t, EdgeUse> edges;
  edges.reserve(mesh.faces.size() * 2);
  for (const auto& f : mesh.faces) {
    bool bad = false;
    for (int i : f)
      if (i < 0 || i >= nv) bad = true;
    if (bad) {
      ++t.invalid_indices;
      continue;
    }
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) {
      ++t.degenerate_faces;
    } else {
      const double area = 0.5 * (mesh.vertices[f[1]] - mesh.vertices[f[0]])
                                    .cross(mesh.vertices[f[2]] - mesh.vertices[f[0]])
                                    .norm();
      if (!(area >= 1e-14)) ++t.degenerate_faces;
    }
    for (int e = 0; e < 3; ++e) {
      const int a = f[e], b = f[(e + 1) % 3];
      if (a == b) continue;
      const std::uint64_t key = (static_cast<std::uint64_t>(std::min(a, b)) << 32) |
                                static_cast<std::uint32_t>(std::max(a, b));
      auto& use = edges[key];
      (a < b ? use.forward : use.backward)++;
    }
  }
  for (const auto& [key, use] : edges) {
    const int n = use.forward + use.backward;
    if (n == 1)
      ++t.boundary_edges;
    else if (n > 2)
      ++t.nonmanifold_edges;
    else if (use.forward != 1)
      ++t.misoriented_edges;
  }
  return t;
}

MassProperties compute_mass_properties(const TriangleMesh& mesh, double mass) {
  // Integrals over signed tetrahedra (origin, a, b, c): volume, first and second moments.
  double vol = 0.0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();  // integral of x x^T dV
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3d& a = mesh.vertices[f[0]];
    const Eigen::Vector3d& b = mesh.vertices[f[1]];
    const Eigen::Vector3d& c = mesh.vertices[f[2]];
    const double v = a.dot(b.cross(c)) / 6.0;
    vol += v;
    first += v * (a + b + c) / 4.0;
    // For a tetrahedron with a vertex at the origin: integral x_i x_j dV =
    // v/20 * (sum over vertices p_i p_j + (sum p)_i (sum p)_j).
    const Eigen::Vector3d s = a + b + c;
    second +=
        v / 20.0 * (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
  }
  if (!(vol > 0.0))
    throw InputError("mass properties: mesh volume is " + std::to_string(vol) +
                     " m^3; a closed outward-oriented mesh is required");
  if (!(mass > 0.0 && std::isfinite(mass)))
    throw InputError("mass properties: mass must be positive, got " + std::to_string(mass));
  MassProperties mp;
  mp.volume = vol;
  mp.mass = mass;
  mp.com = first / vol;
  const double density = mass / vol;
  // Second moment about the COM, then inertia I = tr(S) I3 - S.
  const Eigen::Matrix3d S = density * (second - vol * mp.com * mp.com.transpose());
  mp.inertia = S.trace() * Eigen::Matrix3d::Identity() - S;
  return mp;
}

}  // namespace nbvgrasp
