// Meshes of the Simbody backend's contact surfaces: refined catalog meshes and the closed box and
// capsule meshes of the robot (declared in simbody_backend.hpp, public for the tests).
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <utility>

#include "nbvgrasp/backends/simbody_backend.hpp"
#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::backends {

TriangleMesh refine_mesh(const TriangleMesh& input, double max_edge, std::size_t max_faces) {
  if (!(max_edge > 0.0)) throw InputError("refine_mesh: max_edge must be positive");
  TriangleMesh m = input;
  const double max2 = max_edge * max_edge;
  auto long_edge = [&](int a, int b) {
    return (m.vertices[a] - m.vertices[b]).squaredNorm() > max2;
  };
  for (int pass = 0; pass < 40; ++pass) {
    std::size_t next_faces = 0;
    for (const auto& f : m.faces) {
      int marked = 0;
      for (int k = 0; k < 3; ++k) marked += long_edge(f[k], f[(k + 1) % 3]) ? 1 : 0;
      next_faces += static_cast<std::size_t>(marked) + 1;
    }
    if (next_faces == m.faces.size() || next_faces > max_faces) break;
    // Midpoints in face order, shared by the two faces of an edge (deterministic, conforming).
    std::map<std::pair<int, int>, int> midpoint;
    auto mid = [&](int a, int b) {
      const auto key = std::make_pair(std::min(a, b), std::max(a, b));
      auto it = midpoint.find(key);
      if (it != midpoint.end()) return it->second;
      const int index = static_cast<int>(m.vertices.size());
      m.vertices.push_back(0.5 * (m.vertices[a] + m.vertices[b]));
      midpoint.emplace(key, index);
      return index;
    };
    std::vector<std::array<int, 3>> faces;
    faces.reserve(next_faces);
    for (const auto& f : m.faces) {
      bool e[3];
      int marked = 0;
      for (int k = 0; k < 3; ++k) {
        e[k] = long_edge(f[k], f[(k + 1) % 3]);
        marked += e[k] ? 1 : 0;
      }
      if (marked == 0) {
        faces.push_back(f);
      } else if (marked == 3) {
        const int ab = mid(f[0], f[1]), bc = mid(f[1], f[2]), ca = mid(f[2], f[0]);
        faces.push_back({f[0], ab, ca});
        faces.push_back({ab, f[1], bc});
        faces.push_back({ca, bc, f[2]});
        faces.push_back({ab, bc, ca});
      } else if (marked == 1) {
        int k = 0;
        while (!e[k]) ++k;
        const int a = f[k], b = f[(k + 1) % 3], c = f[(k + 2) % 3];
        const int ab = mid(a, b);
        faces.push_back({a, ab, c});
        faces.push_back({ab, b, c});
      } else {
        int k = 0;  // the unmarked edge becomes c-a
        while (e[k]) ++k;
        const int a = f[(k + 1) % 3], b = f[(k + 2) % 3], c = f[k];
        const int ab = mid(a, b), bc = mid(b, c);
        faces.push_back({ab, b, bc});
        faces.push_back({a, ab, bc});
        faces.push_back({a, bc, c});
      }
    }
    m.faces = std::move(faces);
  }
  return m;
}

TriangleMesh box_mesh(const Eigen::Vector3d& size, const Eigen::Vector3d& center) {
  TriangleMesh m;
  const Eigen::Vector3d h = 0.5 * size;
  for (int i = 0; i < 8; ++i)
    m.vertices.push_back(center + Eigen::Vector3d((i & 1) ? h.x() : -h.x(),
                                                  (i & 2) ? h.y() : -h.y(),
                                                  (i & 4) ? h.z() : -h.z()));
  // Quads counter-clockwise seen from outside.
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.faces.push_back({q[0], q[1], q[2]});
    m.faces.push_back({q[0], q[2], q[3]});
  }
  return m;
}

TriangleMesh capsule_mesh(double radius, double length, int slices, int rings) {
  if (!(radius > 0.0) || !(length >= 0.0) || slices < 3 || rings < 1)
    throw InputError("capsule_mesh: need radius > 0, length >= 0, slices >= 3, rings >= 1");
  // Rings from the top pole down: the upper hemisphere around z = length, the lower one around z =
  // 0; a zero length merges the two equators into one ring.
  std::vector<std::pair<double, double>> ring;  // (z, ring radius)
  for (int i = 1; i <= rings; ++i) {
    const double th = 0.5 * M_PI * i / rings;
    ring.emplace_back(length + radius * std::cos(th), radius * std::sin(th));
  }
  for (int i = (length > 1e-9 ? 0 : 1); i < rings; ++i) {
    const double th = 0.5 * M_PI + 0.5 * M_PI * i / rings;
    ring.emplace_back(radius * std::cos(th), radius * std::sin(th));
  }
  TriangleMesh m;
  m.vertices.emplace_back(0, 0, length + radius);
  for (const auto& [z, r] : ring)
    for (int j = 0; j < slices; ++j) {
      const double ph = 2 * M_PI * j / slices;
      m.vertices.emplace_back(r * std::cos(ph), r * std::sin(ph), z);
    }
  m.vertices.emplace_back(0, 0, -radius);
  const int n = static_cast<int>(ring.size());
  const int south = static_cast<int>(m.vertices.size()) - 1;
  auto at = [&](int i, int j) { return 1 + i * slices + (j % slices); };
  for (int j = 0; j < slices; ++j) m.faces.push_back({0, at(0, j), at(0, j + 1)});
  for (int i = 0; i + 1 < n; ++i)
    for (int j = 0; j < slices; ++j) {
      m.faces.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      m.faces.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  for (int j = 0; j < slices; ++j) m.faces.push_back({south, at(n - 1, j + 1), at(n - 1, j)});
  return m;
}

}  // namespace nbvgrasp::backends
