#pragma once

// Contacts between a finger pad (an ODE box) and an object trimesh, replacing ODE 0.16's
// box-trimesh collider for that pair (docs/PHYSICS.md, "What was wrong"). Two kinds of contact
// points, each with the normal of the feature that is penetrated:
// - object vertices inside the pad: at a sharp vertex (a box corner) the normal of the pad face the
//   vertex's surface faces (a vertex against a face); at a smooth vertex the object's own surface
//   normal there (for a flat pad face touching a smooth surface the two coincide; where the surface
//   meets a pad edge only the object's normal is right);
// - points on the pad's edges and corners inside the object: the outward normal of the nearest
//   object face, depth the distance to it (a pad edge against an object face: on a sphere gripped
//   above its equator the normal leans with the sphere's surface, as the statics of squeeze-out
//   need).
// When there are more candidates than contacts allowed, the deepest is kept and the rest chosen
// farthest-first, so the contact patch keeps its extent (and its resistance to torque).
// Backend-internal: ODE's headers stay out of the public include tree.

#include <array>
#include <cstdint>
#include <vector>

#include <ode/ode.h>
#include <Eigen/Core>

namespace nbvgrasp::backends::ode_internal {

/// One object mesh as the pad collider reads it (its geom frame). Scratch state makes collide()
/// not thread safe: one instance per backend, used by that backend's thread.
class PadContactMesh {
 public:
  /// `xyz`: 3 doubles per vertex; `corners`: 3 vertex indices per triangle (outward winding).
  PadContactMesh(const std::vector<double>& xyz, const std::vector<dTriIndex>& corners);

  /// Writes up to max_contacts contacts of `trimesh` (a geom of this mesh, g1) with `box` (g2) into
  /// `contacts` (stride `skip` bytes) and returns their number. Each normal pushes the trimesh away
  /// from the box (ODE's convention for g1, g2).
  int collide(dGeomID trimesh, dGeomID box, int max_contacts, dContactGeom* contacts,
              int skip) const;

 private:
  struct Candidate {
    Eigen::Vector3d position;  // world
    Eigen::Vector3d normal;    // world, pushes the mesh away from the box
    double depth;
  };

  std::vector<Eigen::Vector3d> vertices_;
  std::vector<Eigen::Vector3d> vertex_normals_;  // area-weighted outward normals
  std::vector<char> smooth_;  // every adjacent face within kSmoothAngle of the vertex normal
  std::vector<std::array<int, 3>> faces_;
  std::vector<Eigen::Vector3d> normals_;              // outward unit face normals
  std::vector<Eigen::Vector3d> centers_;              // face bounding-sphere centres
  std::vector<double> radii_;                         // face bounding-sphere radii
  Eigen::Vector3d center_ = Eigen::Vector3d::Zero();  // mesh bounding sphere
  double radius_ = 0.0;
  mutable std::vector<Candidate> candidates_;
  mutable std::vector<int> near_faces_;
  mutable std::vector<Eigen::Vector3d> near_centers_box_;  // near faces' centres, pad frame
  mutable std::vector<int> edge_faces_;                    // near faces that can touch one edge
  // Supersets of the vertices and faces that collide() can accept for pad centres near `center`
  // (see kNearbySlack), a few kept (two pads, objects sharing this mesh), least recently used
  // replaced. Valid for any geom: they depend only on the geometry.
  struct Nearby {
    Eigen::Vector3d center = Eigen::Vector3d::Zero();  // mesh frame
    double h_norm = -1.0;                              // pad half diagonal they were built for
    std::uint64_t last_use = 0;
    std::vector<int> vertices, faces;
  };
  mutable std::array<Nearby, 4> nearby_;
  mutable std::uint64_t clock_ = 0;
  const Nearby& nearby_lists(const Eigen::Vector3d& center, double h_norm) const;
};

}  // namespace nbvgrasp::backends::ode_internal
