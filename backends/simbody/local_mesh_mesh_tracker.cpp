// The triangle mesh - triangle mesh contact tracker of the Simbody backend.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <map>
#include <set>
#include <utility>
#include <vector>

#include <Simbody.h>

#include "contact_models.hpp"

namespace nbvgrasp::backends::simbody_detail {
namespace {

// Mesh-mesh contact tracker that only visits the contact region. Simbody's own tracker
// (ContactTracker::TriangleMeshTriangleMesh) classifies every face of both meshes on every force
// evaluation (a flood fill over the whole mesh plus ray casts; its cost is in docs/PERFORMANCE.md,
// "Measurements behind the code"); this one finds the intersecting faces by a dual OBB-tree descent
// as Simbody does, then grows the inside region from them through neighbours whose centroids lie
// inside the other mesh. It misses a component buried without touching the other surface (an object
// fully inside another), which a valid simulation never reaches. Produces the same
// TriangleMeshContact, so Simbody's elastic-foundation generator computes the forces unchanged.
class LocalMeshMeshTracker : public SimTK::ContactTracker {
 public:
  using Mesh = SimTK::ContactGeometry::TriangleMesh;
  explicit LocalMeshMeshTracker(bool flat_trees)
      : ContactTracker(Mesh::classTypeId(), Mesh::classTypeId()), flat_trees_(flat_trees) {}

  bool trackContact(const SimTK::Contact& prior, const SimTK::Transform& X_GM1,
                    const SimTK::ContactGeometry& geo1, const SimTK::Transform& X_GM2,
                    const SimTK::ContactGeometry& geo2, SimTK::Real cutoff,
                    SimTK::Contact& current) const override {
    if (cutoff != 0)
      return false;  // proximity queries are not supported (nor by Simbody's tracker)
    const Mesh& mesh1 = Mesh::getAs(geo1);
    const Mesh& mesh2 = Mesh::getAs(geo2);
    const SimTK::Transform X_M1M2 = ~X_GM1 * X_GM2;
    std::set<int> faces1, faces2;
    if (flat_trees_)
      FlatPairQuery(tree(geo1), tree(geo2), mesh2, X_M1M2, faces1, faces2, &scratch_).run();
    else
      intersecting(mesh1, mesh2, mesh1.getOBBTreeNode(), mesh2.getOBBTreeNode(),
                   X_M1M2 * mesh2.getOBBTreeNode().getBounds(), X_M1M2, faces1, faces2);
    if (faces1.empty() && faces2.empty()) {
      current.clear();
      return true;
    }
    grow(mesh1, mesh2, ~X_M1M2, faces1);
    grow(mesh2, mesh1, X_M1M2, faces2);
    current = SimTK::TriangleMeshContact(prior.getSurface1(), prior.getSurface2(), X_M1M2, faces1,
                                         faces2);
    return true;
  }

 private:
  using Node = Mesh::OBBTreeNode;

  // An axis-aligned box tree over a mesh's faces in the mesh frame, built once per mesh: flat
  // arrays, so that the pair descent runs without Simbody's out-of-line OBB accessors.
  struct FlatTree {
    struct Box {
      SimTK::Vec3 center, half;   // in the mesh frame
      int left = -1, right = -1;  // children; -1: leaf with faces[begin, end)
      int begin = 0, end = 0;
    };
    std::vector<Box> boxes;  // root first
    std::vector<int> faces;
    // Every face as `intersecting` builds mesh1's triangles (identity transform): the same bits,
    // built once instead of once per leaf pair.
    std::vector<SimTK::Geo::Triangle> triangles;
  };

  static FlatTree build_tree(const Mesh& mesh) {
    FlatTree t;
    const int nf = mesh.getNumFaces();
    std::vector<SimTK::Vec3> centroid(nf);
    t.faces.resize(nf);
    t.triangles.reserve(nf);
    for (int f = 0; f < nf; ++f) {
      centroid[f] = mesh.findCentroid(f);
      t.faces[f] = f;
      t.triangles.push_back(triangle(mesh, f, SimTK::Transform()));
    }
    build_node(mesh, centroid, 0, nf, &t);
    return t;
  }

  static int build_node(const Mesh& mesh, const std::vector<SimTK::Vec3>& centroid, int begin,
                        int end, FlatTree* t) {
    SimTK::Vec3 lo(std::numeric_limits<double>::infinity()), hi(-lo);
    SimTK::Vec3 clo = lo, chi = hi;
    for (int k = begin; k < end; ++k) {
      const int f = t->faces[k];
      for (int c = 0; c < 3; ++c) {
        const SimTK::Vec3& p = mesh.getVertexPosition(mesh.getFaceVertex(f, c));
        for (int a = 0; a < 3; ++a) {
          lo[a] = std::min(lo[a], p[a]);
          hi[a] = std::max(hi[a], p[a]);
        }
      }
      for (int a = 0; a < 3; ++a) {
        clo[a] = std::min(clo[a], centroid[f][a]);
        chi[a] = std::max(chi[a], centroid[f][a]);
      }
    }
    const int index = static_cast<int>(t->boxes.size());
    t->boxes.emplace_back();
    // Padded by a relative 1e-9 so that rounding in the separating-axis test never drops a face
    // that touches the box surface.
    const double pad = 1e-9 * std::max(1.0, (hi - lo).norm());
    t->boxes[index].center = 0.5 * (lo + hi);
    t->boxes[index].half = 0.5 * (hi - lo) + SimTK::Vec3(pad);
    t->boxes[index].begin = begin;
    t->boxes[index].end = end;
    if (end - begin <= kLeafFaces) return index;
    int axis = 0;
    for (int a = 1; a < 3; ++a)
      if (chi[a] - clo[a] > chi[axis] - clo[axis]) axis = a;
    const int mid = begin + (end - begin) / 2;
    std::nth_element(t->faces.begin() + begin, t->faces.begin() + mid, t->faces.begin() + end,
                     [&](int a, int b) {
                       return centroid[a][axis] < centroid[b][axis] ||
                              (centroid[a][axis] == centroid[b][axis] && a < b);
                     });
    const int left = build_node(mesh, centroid, begin, mid, t);
    const int right = build_node(mesh, centroid, mid, end, t);
    t->boxes[index].left = left;
    t->boxes[index].right = right;
    return index;
  }

  const FlatTree& tree(const SimTK::ContactGeometry& geo) const {
    auto it = trees_.find(&geo.getImpl());
    if (it != trees_.end()) return it->second;
    return trees_.emplace(&geo.getImpl(), build_tree(Mesh::getAs(geo))).first->second;
  }

  // Per-query caches, kept between queries so that a query allocates nothing: an entry is valid
  // when its stamp equals the query's.
  struct Scratch {
    std::vector<SimTK::Vec3> center2;
    std::vector<SimTK::Geo::Triangle> tri2;
    std::vector<unsigned> center_stamp, tri_stamp;
    unsigned stamp = 0;
  };

  // One pair query: every pair of overlapping triangles, found through the two trees with the
  // separating-axis test of two boxes (mesh2's boxes are oriented in mesh1's frame). Triangles are
  // built exactly as `intersecting` builds them, so the face sets are the same.
  class FlatPairQuery {
   public:
    FlatPairQuery(const FlatTree& t1, const FlatTree& t2, const Mesh& m2,
                  const SimTK::Transform& X_M1M2, std::set<int>& faces1, std::set<int>& faces2,
                  Scratch* scratch)
        : t1_(t1), t2_(t2), m2_(m2), X_(X_M1M2), faces1_(faces1), faces2_(faces2), sc_(*scratch) {
      const SimTK::Rotation& R = X_.R();
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
          R_[i][j] = R[i][j];
          abs_R_[i][j] = std::abs(R_[i][j]) + 1e-12;
        }
      const std::size_t nb = t2_.boxes.size(), nf = static_cast<std::size_t>(m2_.getNumFaces());
      if (sc_.center2.size() < nb) {
        sc_.center2.resize(nb);
        sc_.center_stamp.resize(nb, 0);
      }
      if (sc_.tri2.size() < nf) {
        sc_.tri2.resize(nf);
        sc_.tri_stamp.resize(nf, 0);
      }
      if (++sc_.stamp == 0) {  // wrapped: no stale entry may match
        std::fill(sc_.center_stamp.begin(), sc_.center_stamp.end(), 0);
        std::fill(sc_.tri_stamp.begin(), sc_.tri_stamp.end(), 0);
        sc_.stamp = 1;
      }
    }
    void run() { descend(0, 0); }

   private:
    const SimTK::Vec3& center2(int b) {
      if (sc_.center_stamp[b] != sc_.stamp) {
        sc_.center2[b] = X_ * t2_.boxes[b].center;
        sc_.center_stamp[b] = sc_.stamp;
      }
      return sc_.center2[b];
    }

    // Separating-axis test of box a (axis-aligned in mesh1) and box b (mesh2's frame, rotated by
    // R).
    bool overlap(int a, int b) {
      const FlatTree::Box& A = t1_.boxes[a];
      const FlatTree::Box& B = t2_.boxes[b];
      const SimTK::Vec3 d = center2(b) - A.center;
      const SimTK::Vec3& ea = A.half;
      const SimTK::Vec3& eb = B.half;
      // Axes of A.
      for (int i = 0; i < 3; ++i) {
        const double rb = eb[0] * abs_R_[i][0] + eb[1] * abs_R_[i][1] + eb[2] * abs_R_[i][2];
        if (std::abs(d[i]) > ea[i] + rb) return false;
      }
      // Axes of B.
      for (int j = 0; j < 3; ++j) {
        const double ra = ea[0] * abs_R_[0][j] + ea[1] * abs_R_[1][j] + ea[2] * abs_R_[2][j];
        const double t = d[0] * R_[0][j] + d[1] * R_[1][j] + d[2] * R_[2][j];
        if (std::abs(t) > ra + eb[j]) return false;
      }
      // Cross products A_i x B_j.
      for (int i = 0; i < 3; ++i) {
        const int i1 = (i + 1) % 3, i2 = (i + 2) % 3;
        for (int j = 0; j < 3; ++j) {
          const int j1 = (j + 1) % 3, j2 = (j + 2) % 3;
          const double ra = ea[i1] * abs_R_[i2][j] + ea[i2] * abs_R_[i1][j];
          const double rb = eb[j1] * abs_R_[i][j2] + eb[j2] * abs_R_[i][j1];
          const double t = d[i2] * R_[i1][j] - d[i1] * R_[i2][j];
          if (std::abs(t) > ra + rb) return false;
        }
      }
      return true;
    }

    const SimTK::Geo::Triangle& triangle2(int face) {
      if (sc_.tri_stamp[face] != sc_.stamp) {
        sc_.tri2[face] = triangle(m2_, face, X_);
        sc_.tri_stamp[face] = sc_.stamp;
      }
      return sc_.tri2[face];
    }

    void descend(int a, int b) {
      if (!overlap(a, b)) return;
      const FlatTree::Box& A = t1_.boxes[a];
      const FlatTree::Box& B = t2_.boxes[b];
      const bool leaf_a = A.left < 0, leaf_b = B.left < 0;
      const double va = A.half[0] * A.half[1] * A.half[2];
      const double vb = B.half[0] * B.half[1] * B.half[2];
      if (!leaf_a && (leaf_b || va >= vb)) {
        descend(A.left, b);
        descend(A.right, b);
        return;
      }
      if (!leaf_b) {
        descend(a, B.left);
        descend(a, B.right);
        return;
      }
      for (int k2 = B.begin; k2 < B.end; ++k2) {
        const int f2 = t2_.faces[k2];
        const SimTK::Geo::Triangle& tb = triangle2(f2);
        for (int k1 = A.begin; k1 < A.end; ++k1) {
          const int f1 = t1_.faces[k1];
          if (tb.overlapsTriangle(t1_.triangles[f1])) {
            faces1_.insert(f1);
            faces2_.insert(f2);
          }
        }
      }
    }

    const FlatTree& t1_;
    const FlatTree& t2_;
    const Mesh& m2_;
    const SimTK::Transform& X_;
    std::set<int>& faces1_;
    std::set<int>& faces2_;
    Scratch& sc_;
    double R_[3][3], abs_R_[3][3];
  };

  static constexpr int kLeafFaces = 4;
  bool flat_trees_;
  mutable std::map<const void*, FlatTree> trees_;
  mutable Scratch scratch_;

  static SimTK::Geo::Triangle triangle(const Mesh& m, int face, const SimTK::Transform& X) {
    return SimTK::Geo::Triangle(X * m.getVertexPosition(m.getFaceVertex(face, 0)),
                                X * m.getVertexPosition(m.getFaceVertex(face, 1)),
                                X * m.getVertexPosition(m.getFaceVertex(face, 2)));
  }

  static double volume(const SimTK::OrientedBoundingBox& b) {
    const SimTK::Vec3& s = b.getSize();
    return s[0] * s[1] * s[2];
  }

  // Faces of mesh1 and mesh2 whose triangles overlap; node2_M1 is node2's box in mesh1's frame.
  static void intersecting(const Mesh& mesh1, const Mesh& mesh2, const Node& node1,
                           const Node& node2, const SimTK::OrientedBoundingBox& node2_M1,
                           const SimTK::Transform& X_M1M2, std::set<int>& faces1,
                           std::set<int>& faces2) {
    if (!node1.getBounds().intersectsBox(node2_M1)) return;
    const bool leaf1 = node1.isLeafNode(), leaf2 = node2.isLeafNode();
    // Descend into the larger box first so that both trees shrink together.
    if (!leaf1 && (leaf2 || volume(node1.getBounds()) >= volume(node2_M1))) {
      intersecting(mesh1, mesh2, node1.getFirstChildNode(), node2, node2_M1, X_M1M2, faces1,
                   faces2);
      intersecting(mesh1, mesh2, node1.getSecondChildNode(), node2, node2_M1, X_M1M2, faces1,
                   faces2);
      return;
    }
    if (!leaf2) {
      const Node a = node2.getFirstChildNode(), b = node2.getSecondChildNode();
      intersecting(mesh1, mesh2, node1, a, X_M1M2 * a.getBounds(), X_M1M2, faces1, faces2);
      intersecting(mesh1, mesh2, node1, b, X_M1M2 * b.getBounds(), X_M1M2, faces1, faces2);
      return;
    }
    const SimTK::Array_<int>& t1 = node1.getTriangles();
    const SimTK::Array_<int>& t2 = node2.getTriangles();
    for (int f2 : t2) {
      const SimTK::Geo::Triangle a = triangle(mesh2, f2, X_M1M2);
      for (int f1 : t1)
        if (a.overlapsTriangle(triangle(mesh1, f1, SimTK::Transform()))) {
          faces1.insert(f1);
          faces2.insert(f2);
        }
    }
  }

  // Adds to `faces` (the intersecting faces of `mesh`) every face connected to them through faces
  // whose centroid is inside `other`; X_OM is mesh's frame in other's.
  static void grow(const Mesh& mesh, const Mesh& other, const SimTK::Transform& X_OM,
                   std::set<int>& faces) {
    std::vector<int> queue(faces.begin(), faces.end());
    std::set<int> visited(faces.begin(), faces.end());
    while (!queue.empty()) {
      const int face = queue.back();
      queue.pop_back();
      for (int k = 0; k < 3; ++k) {
        const int edge = mesh.getFaceEdge(face, k);
        const int next = mesh.getEdgeFace(edge, 0) == face ? mesh.getEdgeFace(edge, 1)
                                                           : mesh.getEdgeFace(edge, 0);
        if (!visited.insert(next).second) continue;
        bool inside = false;
        SimTK::UnitVec3 normal;
        other.findNearestPoint(X_OM * mesh.findCentroid(next), inside, normal);
        if (!inside) continue;
        faces.insert(next);
        queue.push_back(next);
      }
    }
  }
};

}  // namespace

SimTK::ContactTracker* new_local_mesh_mesh_tracker(bool flat_trees) {
  return new LocalMeshMeshTracker(flat_trees);
}

}  // namespace nbvgrasp::backends::simbody_detail
