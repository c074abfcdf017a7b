#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/aabb.hpp"
#include "nbvgrasp/core/geometry.hpp"

namespace nbvgrasp {

/// Indexed triangle mesh; faces are counter-clockwise seen from outside (outward normals).
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<int, 3>> faces;

  bool empty() const { return faces.empty(); }
  Aabb bounds() const;
  double surface_area() const;
  /// Signed volume by the divergence theorem: positive for a closed, outward-oriented mesh.
  double signed_volume() const;
  /// The mesh with every vertex mapped through T.
  TriangleMesh transformed(const Pose& T) const;
  Eigen::Vector3d face_normal(std::size_t f) const;
};

/// Topology of a mesh as indexed (no welding by position).
struct MeshTopology {
  std::size_t boundary_edges = 0;     ///< edges used by one face
  std::size_t nonmanifold_edges = 0;  ///< edges used by more than two faces
  std::size_t misoriented_edges = 0;  ///< two-face edges traversed in the same direction by both
  std::size_t degenerate_faces = 0;   ///< repeated vertex index or area below 1e-14 m^2
  std::size_t invalid_indices = 0;    ///< face indices outside the vertex array
  std::size_t nonfinite_vertices = 0;
  bool closed() const { return boundary_edges == 0; }
  bool manifold() const { return nonmanifold_edges == 0 && misoriented_edges == 0; }
  bool valid() const {
    return closed() && manifold() && degenerate_faces == 0 && invalid_indices == 0 &&
           nonfinite_vertices == 0;
  }
  /// A short human-readable list of the problems, empty when valid().
  std::string describe() const;
};

MeshTopology analyze_topology(const TriangleMesh& mesh);

/// Mass properties of a solid of uniform density bounded by a closed mesh.
struct MassProperties {
  double mass = 0.0;
  double volume = 0.0;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  /// Inertia tensor about the centre of mass, on the mesh axes (kg m^2).
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();
};

/// Exact polyhedral mass properties (signed tetrahedra from the origin). Throws InputError when the
/// mesh volume is not positive.
MassProperties compute_mass_properties(const TriangleMesh& mesh, double mass);

}  // namespace nbvgrasp
