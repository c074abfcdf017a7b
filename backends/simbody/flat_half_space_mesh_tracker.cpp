// The half-space - triangle mesh contact tracker of the Simbody backend.
#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <utility>
#include <vector>

#include <Simbody.h>

#include "contact_models.hpp"

namespace nbvgrasp::backends::simbody_detail {
namespace {

// Half-space against triangle mesh with flat arrays. Simbody's own tracker
// (ContactTracker::HalfSpaceTriangleMesh) descends the mesh's OBB tree through out-of-line
// accessors on every force evaluation, a large share of a YCB grasp's run time
// (docs/PERFORMANCE.md). This one keeps each mesh's vertices and the faces around each vertex in
// arrays built once, leaves a mesh whose bounding sphere is above the surface at once, and
// otherwise lists the faces with a vertex below the surface: the faces Simbody's tracker lists (a
// face counts as soon as one vertex is below), in the same order, so the elastic-foundation force
// is unchanged.
class FlatHalfSpaceMeshTracker : public SimTK::ContactTracker {
 public:
  using Mesh = SimTK::ContactGeometry::TriangleMesh;
  FlatHalfSpaceMeshTracker()
      : ContactTracker(SimTK::ContactGeometry::HalfSpace::classTypeId(), Mesh::classTypeId()) {}

  bool trackContact(const SimTK::Contact& prior, const SimTK::Transform& X_GH,
                    const SimTK::ContactGeometry&, const SimTK::Transform& X_GM,
                    const SimTK::ContactGeometry& geo_mesh, SimTK::Real cutoff,
                    SimTK::Contact& current) const override {
    if (cutoff != 0)
      return false;  // proximity queries are not supported (nor by Simbody's tracker)
    const Flat& m = flat(geo_mesh);
    const SimTK::Transform X_HM = ~X_GH * X_GM;
    // The half-space is x <= 0 of its frame: its outward normal, in the mesh frame, is the
    // frame's -x axis; a mesh point p is below the surface when dot(p, n) < height.
    const SimTK::UnitVec3 n = -(~X_HM.R()).x();
    const double height = SimTK::dot((~X_HM).p(), n);
    if (SimTK::dot(m.center, n) - m.radius >= height) {
      current.clear();
      return true;
    }
    std::set<int> inside;
    for (std::size_t v = 0; v < m.vertices.size(); ++v) {
      if (!(SimTK::dot(m.vertices[v], n) < height)) continue;
      for (int k = m.first_face[v]; k < m.first_face[v + 1]; ++k) inside.insert(m.faces[k]);
    }
    if (inside.empty()) {
      current.clear();
      return true;
    }
    current = SimTK::TriangleMeshContact(prior.getSurface1(), prior.getSurface2(), X_HM,
                                         std::set<int>(), inside);
    return true;
  }

 private:
  struct Flat {
    std::vector<SimTK::Vec3> vertices;
    std::vector<int> first_face;  // faces of vertex v: faces[first_face[v] .. first_face[v + 1])
    std::vector<int> faces;
    SimTK::Vec3 center{0};
    double radius = 0.0;
  };

  // Built on first use; keyed by the geometry's shared implementation, which every copy of the
  // ContactGeometry handle refers to.
  const Flat& flat(const SimTK::ContactGeometry& geo) const {
    auto it = flat_.find(&geo.getImpl());
    if (it != flat_.end()) return it->second;
    const Mesh& mesh = Mesh::getAs(geo);
    Flat f;
    const int nv = mesh.getNumVertices(), nf = mesh.getNumFaces();
    f.vertices.resize(nv);
    SimTK::Vec3 lo(std::numeric_limits<double>::infinity()), hi(-lo);
    for (int v = 0; v < nv; ++v) {
      f.vertices[v] = mesh.getVertexPosition(v);
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], f.vertices[v][a]);
        hi[a] = std::max(hi[a], f.vertices[v][a]);
      }
    }
    f.center = 0.5 * (lo + hi);
    for (const SimTK::Vec3& p : f.vertices) f.radius = std::max(f.radius, (p - f.center).norm());
    f.radius *= 1.0 + 1e-12;  // never leave out a vertex on the sphere by rounding
    f.first_face.assign(nv + 1, 0);
    for (int face = 0; face < nf; ++face)
      for (int k = 0; k < 3; ++k) ++f.first_face[mesh.getFaceVertex(face, k) + 1];
    for (int v = 0; v < nv; ++v) f.first_face[v + 1] += f.first_face[v];
    f.faces.resize(f.first_face[nv]);
    std::vector<int> fill(f.first_face.begin(), f.first_face.end() - 1);
    for (int face = 0; face < nf; ++face)
      for (int k = 0; k < 3; ++k) f.faces[fill[mesh.getFaceVertex(face, k)]++] = face;
    return flat_.emplace(&geo.getImpl(), std::move(f)).first->second;
  }

  mutable std::map<const void*, Flat> flat_;
};

}  // namespace

SimTK::ContactTracker* new_flat_half_space_mesh_tracker() { return new FlatHalfSpaceMeshTracker(); }

}  // namespace nbvgrasp::backends::simbody_detail
