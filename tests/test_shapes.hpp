#pragma once

// Analytic shapes shared by the tests: meshes whose volume, inertia and surfaces are known exactly.

#include <cmath>

#include "nbvgrasp/core/triangle_mesh.hpp"

namespace nbvgrasp::test {

/// Axis-aligned box centred at the origin with full side lengths `size`, outward faces.
inline TriangleMesh make_box(const Eigen::Vector3d& size) {
  TriangleMesh m;
  const Eigen::Vector3d h = 0.5 * size;
  for (int i = 0; i < 8; ++i)
    m.vertices.emplace_back((i & 1) ? h.x() : -h.x(), (i & 2) ? h.y() : -h.y(),
                            (i & 4) ? h.z() : -h.z());
  // Each quad listed counter-clockwise seen from outside.
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& q : quads) {
    m.faces.push_back({q[0], q[1], q[2]});
    m.faces.push_back({q[0], q[2], q[3]});
  }
  return m;
}

/// UV sphere of radius r centred at the origin (outward faces).
inline TriangleMesh make_sphere(double r, int stacks = 32, int slices = 64) {
  TriangleMesh m;
  m.vertices.emplace_back(0, 0, r);
  for (int i = 1; i < stacks; ++i) {
    const double th = M_PI * i / stacks;
    for (int j = 0; j < slices; ++j) {
      const double ph = 2 * M_PI * j / slices;
      m.vertices.emplace_back(r * std::sin(th) * std::cos(ph), r * std::sin(th) * std::sin(ph),
                              r * std::cos(th));
    }
  }
  m.vertices.emplace_back(0, 0, -r);
  const int south = static_cast<int>(m.vertices.size()) - 1;
  auto ring = [&](int i, int j) { return 1 + (i - 1) * slices + (j % slices); };
  for (int j = 0; j < slices; ++j) m.faces.push_back({0, ring(1, j), ring(1, j + 1)});
  for (int i = 1; i < stacks - 1; ++i)
    for (int j = 0; j < slices; ++j) {
      m.faces.push_back({ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
      m.faces.push_back({ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
    }
  for (int j = 0; j < slices; ++j)
    m.faces.push_back({south, ring(stacks - 1, j + 1), ring(stacks - 1, j)});
  return m;
}

/// Closed cylinder of radius r and height h along z, centred at the origin (outward faces).
inline TriangleMesh make_cylinder(double r, double h, int slices = 64, int stacks = 8) {
  TriangleMesh m;
  m.vertices.emplace_back(0, 0, 0.5 * h);
  for (int i = 0; i <= stacks; ++i) {
    const double z = 0.5 * h - h * i / stacks;
    for (int j = 0; j < slices; ++j) {
      const double ph = 2 * M_PI * j / slices;
      m.vertices.emplace_back(r * std::cos(ph), r * std::sin(ph), z);
    }
  }
  m.vertices.emplace_back(0, 0, -0.5 * h);
  const int south = static_cast<int>(m.vertices.size()) - 1;
  auto ring = [&](int i, int j) { return 1 + i * slices + (j % slices); };
  for (int j = 0; j < slices; ++j) m.faces.push_back({0, ring(0, j), ring(0, j + 1)});
  for (int i = 0; i < stacks; ++i)
    for (int j = 0; j < slices; ++j) {
      m.faces.push_back({ring(i, j), ring(i + 1, j), ring(i + 1, j + 1)});
      m.faces.push_back({ring(i, j), ring(i + 1, j + 1), ring(i, j + 1)});
    }
  for (int j = 0; j < slices; ++j) m.faces.push_back({south, ring(stacks, j + 1), ring(stacks, j)});
  return m;
}

}  // namespace nbvgrasp::test
