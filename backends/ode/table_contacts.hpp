#pragma once

// Contacts of an object trimesh with the table plane, with exactly the output of ODE 0.16's
// dCollideTrimeshPlane (the first max_contacts vertices below the plane, each vertex once, in the
// order of the triangles' corners) but cheaper: it returns at once when the trimesh's box lies
// above the plane (ODE walks all ~1500 triangles of a collision mesh every step to find nothing),
// and it reads the vertices directly instead of through OPCODE's per-triangle fetch and ODE's
// per-call reset of a vertex-use cache. Backend-internal: ODE's headers stay out of the public
// include tree.

#include <vector>

#include <ode/ode.h>

namespace nbvgrasp::backends::ode_internal {

/// A trimesh as ODE's collider reads it: vertices rounded to float (OPCODE stores floats) and the
/// triangle corners in ODE's order. Its scratch state makes collide() not thread safe: one instance
/// per backend, used by that backend's thread.
class TableContactMesh {
 public:
  /// `xyz`: 3 doubles per vertex; `corners`: 3 vertex indices per triangle (as given to
  /// dGeomTriMeshDataBuild*).
  TableContactMesh(const std::vector<double>& xyz, const std::vector<dTriIndex>& corners);

  /// Writes up to max_contacts contacts of `trimesh` (a geom of this mesh) with `plane` into
  /// `contacts` (stride `skip` bytes) and returns their number, as
  /// dCollide(trimesh, plane, max_contacts, contacts, skip) does.
  int collide(dGeomID trimesh, dGeomID plane, int max_contacts, dContactGeom* contacts,
              int skip) const;

  /// The same contacts chosen over the whole support instead of in corner order: every vertex
  /// below the plane is a candidate; the deepest is kept, then the candidate farthest from those
  /// kept, until max_contacts. ODE's first-max_contacts rule puts all contacts of a mesh whose
  /// bottom vertices are listed ring by ring (a cylinder's cap) on one side of its footprint, and
  /// the object rocks on them.
  int collide_spread(dGeomID trimesh, dGeomID plane, int max_contacts, dContactGeom* contacts,
                     int skip) const;

 private:
  std::vector<double> xyz_;   // float-rounded, 3 per vertex
  std::vector<int> corners_;  // vertex index per triangle corner
  struct Entry {
    int vertex;  // vertex index
    int corner;  // its first corner
  };
  std::vector<Entry> order_;  // every vertex once, spatially sorted (runs of kChunk)
  static constexpr std::size_t kChunk = 16;
  struct Chunk {
    double center[3] = {0, 0, 0};  // bounding sphere of kChunk consecutive order_ entries
    double radius = 0.0;
  };
  std::vector<Chunk> chunks_;
  struct Hit {
    int corner;  // the vertex's first corner
    double w[3];
    double depth;
  };
  mutable std::vector<Hit> hits_;          // scratch: the vertices below the plane
  mutable std::vector<dContactGeom> all_;  // scratch of collide_spread
};

}  // namespace nbvgrasp::backends::ode_internal
