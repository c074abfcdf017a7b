// Simbody implementation of sim::PhysicsBackend: the only translation unit that includes
// <Simbody.h>.
//
// Model (docs/ENGINES.md): the table is a HalfSpace on Ground (rotated so that its outward normal
// is +z); objects are Free bodies whose frame is the object (COM) frame, with refined catalog
// collision meshes as ContactGeometry::TriangleMesh surfaces (elastic-foundation contact); the
// Panda is a chain of Pin mobilizers whose F frames are the DH frames at q = 0, so that each Pin
// angle is the joint angle and each body frame the DH link frame; the hand is welded to link 7 and
// carries two Slider fingers with box-mesh pads. Simbody silently ignores unsupported shape pairs
// (brick-mesh, cylinder-anything), so every robot surface is a closed mesh too: capsule meshes on
// links 2-7, box meshes for the palm and fingers. Every robot surface is in one contact clique (no
// self-contact). Gravity is excluded on every robot body (a gravity-compensated arm). Joint drives
// are a Force::Custom: a velocity servo (v_d = Kp (q_d - q) or the commanded velocity, capped at
// the velocity limit and braked before the joint limits) whose torque saturates smoothly at the
// torque limit; MobilityLinearStops are the hard stops. Integration: CPodes (BDF, Newton) at
// accuracy 1e-3, stopping exactly at every step() end.

#include "nbvgrasp/backends/simbody_backend.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <Simbody.h>
#include <Eigen/Eigenvalues>

#include "nbvgrasp/backends/backend_bodies.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::backends {

// ---------------------------------------------------------------------------------------------------
// Mesh helpers (public for the tests).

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

namespace {

using sim::BodyHandle;
using sim::BodyInfo;
using sim::BodyKind;
using sim::kNoBody;

// ---- engine constants (docs/ENGINES.md) ----
constexpr double kGravity = 9.81;
constexpr double kArmPositionGain = 20.0;        // 1/s: v_d = gain * (q_d - q), as the ODE backend
constexpr double kArmVelocityBandwidth = 200.0;  // rad/s: servo damping = bandwidth * M_ii(q0)
constexpr double kArmMinInertia = 0.01;          // kg m^2: floor of M_ii for the damping
constexpr double kLimitGain = 50.0;              // 1/s: v_d <= gain * (distance to the limit)
constexpr double kLimitBrake = 20.0;             // rad/s^2: v_d <= sqrt(2 a d) before a limit
constexpr double kStopStiffness = 1e4;           // N m/rad: hard joint stops beyond the limits
constexpr double kStopDissipation = 1.0;         // s/rad
// Fingers follow a reference that moves at the commanded speed toward the commanded width; the PD
// force toward it saturates smoothly at max_force, so a blocked finger pushes with max_force.
constexpr double kFingerStiffness = 1e4;        // N/m (saturates 5 mm behind the reference at 20 N)
constexpr double kFingerStopStiffness = 1e5;    // N/m
constexpr double kFingerStopDissipation = 1.0;  // s/m
// Integrator work bounds: internal steps per CPodes call, and per step() call before the
// integration counts as stalled (a PhysicsError: at the 5 ms maximum step a step() of 10 s needs
// 2000; a million means steps of a microsecond or less over a whole second).
constexpr int kInternalStepLimit = 20000;
constexpr long kMaxInternalSteps = 1000000;

SimTK::Vec3 to_vec3(const Eigen::Vector3d& v) { return SimTK::Vec3(v.x(), v.y(), v.z()); }
Eigen::Vector3d from_vec3(const SimTK::Vec3& v) { return Eigen::Vector3d(v[0], v[1], v[2]); }

SimTK::Transform to_transform(const Pose& T) {
  SimTK::Mat33 R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = T.linear()(r, c);
  return SimTK::Transform(SimTK::Rotation(R), to_vec3(T.translation()));
}

Pose from_transform(const SimTK::Transform& X) {
  Pose T = Pose::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = X.R().asMat33()(r, c);
  T.translation() = from_vec3(X.p());
  return T;
}

Pose translation(const Eigen::Vector3d& t) {
  Pose T = Pose::Identity();
  T.translation() = t;
  return T;
}

Pose rot_z(double angle) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

// Mass properties with the inertia about the body origin (Simbody's convention), from an inertia
// about the COM; throws InputError when the tensor is not physical.
SimTK::MassProperties mass_properties(double mass, const Eigen::Vector3d& com,
                                      const Eigen::Matrix3d& I, const std::string& what) {
  const Eigen::Matrix3d S = 0.5 * (I + I.transpose());
  const Eigen::Vector3d d = S.diagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(S);
  const Eigen::Vector3d p = eig.eigenvalues();
  const bool ok = mass > 0.0 && std::isfinite(mass) && S.allFinite() && p.minCoeff() > 0.0 &&
                  p[0] + p[1] >= p[2] * (1 - 1e-9) && p[0] + p[2] >= p[1] * (1 - 1e-9) &&
                  p[1] + p[2] >= p[0] * (1 - 1e-9) && d.minCoeff() > 0.0;
  if (!ok)
    throw InputError(
        what + ": mass " + std::to_string(mass) +
        " kg with this inertia tensor is not physical (positive definite, triangle inequality)");
  const SimTK::Inertia central(S(0, 0), S(1, 1), S(2, 2), S(0, 1), S(0, 2), S(1, 2));
  return SimTK::MassProperties(mass, to_vec3(com), central.shiftFromMassCenter(to_vec3(com), mass));
}

SimTK::ContactGeometry::TriangleMesh to_contact_mesh(const TriangleMesh& mesh,
                                                     const std::string& what) {
  const MeshTopology topo = analyze_topology(mesh);
  if (!topo.valid())
    throw InputError(what +
                     ": the contact mesh must be a closed, consistently oriented 2-manifold (" +
                     topo.describe() + ")");
  SimTK::Array_<SimTK::Vec3> vertices;
  SimTK::Array_<int> faces;
  vertices.reserve(static_cast<unsigned>(mesh.vertices.size()));
  for (const auto& v : mesh.vertices) vertices.push_back(to_vec3(v));
  faces.reserve(static_cast<unsigned>(3 * mesh.faces.size()));
  for (const auto& f : mesh.faces)
    for (int k = 0; k < 3; ++k) faces.push_back(f[k]);
  try {
    return SimTK::ContactGeometry::TriangleMesh(vertices, faces);
  } catch (const std::exception& e) {
    throw InputError(what + ": Simbody rejected the contact mesh: " + e.what());
  }
}

// Half-space against triangle mesh with flat arrays. Simbody's own tracker
// (ContactTracker::HalfSpaceTriangleMesh) descends the mesh's OBB tree through out-of-line
// accessors on every force evaluation: a quarter of a YCB grasp's run time (docs/PERFORMANCE.md).
// This one keeps each mesh's vertices and the faces around each vertex in arrays built once, leaves
// a mesh whose bounding sphere is above the surface at once, and otherwise lists the faces with a
// vertex below the surface: the faces Simbody's tracker lists (a face counts as soon as one vertex
// is below), in the same order, so the elastic-foundation force is unchanged.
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

// Mesh-mesh contact tracker that only visits the contact region. Simbody's own tracker
// (ContactTracker::TriangleMeshTriangleMesh) classifies every face of both meshes on every force
// evaluation (a flood fill over the whole mesh plus ray casts), about 150 us per pad-object pair
// for a 1500-face catalog mesh; this one finds the intersecting faces by a dual OBB-tree descent as
// Simbody does, then grows the inside region from them through neighbours whose centroids lie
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

// Elastic-foundation contact force for TriangleMeshContact (mesh-mesh and mesh-half-space),
// replacing Simbody's ContactForceGenerator::ElasticFoundation. Same spring model: one spring per
// face of a mesh whose centroid lies inside the other surface, pressure = k x / h (k the series
// combination of the two materials' stiffnesses, h the mean layer thickness, x the distance to the
// other surface), scaled by (1 + c dx/dt) (Hunt-Crossley). The difference is friction: Simbody's
// Stribeck curve rises as the cube of the slip speed below the transition velocity v_t, so an
// object held against gravity creeps and the stiff cubic makes CPodes' Newton iterations fail; here
// mu(v) = mu v / sqrt(v^2 + v_t^2), linear near zero (a held object creeps at v_t * F_needed /
// F_max) and smooth everywhere.
class FoundationContactForce : public SimTK::ContactForceGenerator {
 public:
  /// `rolling`: rolling and spinning resistance (m), as ODE's dContactRolling rho: a torque
  /// opposing the relative angular velocity w, of magnitude rolling * N * |w| / sqrt(|w|^2 +
  /// w_t^2) (N the contact's normal force; w_t the friction transition velocity over 5 cm).
  explicit FoundationContactForce(double rolling)
      : ContactForceGenerator(SimTK::TriangleMeshContact::classTypeId()), rolling_(rolling) {}

  void calcContactForce(const SimTK::State&, const SimTK::Contact& overlap,
                        const SimTK::SpatialVec& V_S1S2, SimTK::ContactForce& out) const override {
    using Mesh = SimTK::ContactGeometry::TriangleMesh;
    const auto& contact = SimTK::TriangleMeshContact::getAs(overlap);
    const SimTK::ContactTrackerSubsystem& tracker =
        getCompliantContactSubsystem().getContactTrackerSubsystem();
    const SimTK::ContactSurface& surf1 = tracker.getContactSurface(contact.getSurface1());
    const SimTK::ContactSurface& surf2 = tracker.getContactSurface(contact.getSurface2());
    const SimTK::ContactMaterial& m1 = surf1.getMaterial();
    const SimTK::ContactMaterial& m2 = surf2.getMaterial();
    const double k1 = m1.getStiffness(), k2 = m2.getStiffness();
    const double h = 0.5 * (surf1.getThickness() + surf2.getThickness());
    const double K = k1 * k2 / (k1 + k2) / h;  // N/m^3
    const double c = 0.5 * (m1.getDissipation() + m2.getDissipation());
    const double u1 = m1.getStaticFriction(), u2 = m2.getStaticFriction();
    const double mu = u1 + u2 > 0.0 ? 2.0 * u1 * u2 / (u1 + u2) : 0.0;
    const double vt = getCompliantContactSubsystem().getTransitionVelocity();
    const SimTK::Transform& X_S1S2 = contact.getTransform();

    // Springs in S1: position, direction of the force on surface 2, penetration, area.
    struct Spring {
      SimTK::Vec3 point;
      SimTK::Vec3 n;
      double x, area;
    };
    std::vector<Spring> springs;
    const SimTK::ContactGeometry& g1 = surf1.getShape();
    const SimTK::ContactGeometry& g2 = surf2.getShape();
    const bool mesh_pair = Mesh::isInstance(g1) && Mesh::isInstance(g2);
    if (Mesh::isInstance(g1)) {
      const Mesh& mesh = Mesh::getAs(g1);
      const SimTK::Transform X_S2S1 = ~X_S1S2;
      for (int f : contact.getSurface1Faces()) {
        const SimTK::Vec3 centroid = mesh.findCentroid(f);
        bool inside = false;
        SimTK::UnitVec3 normal;
        const SimTK::Vec3 nearest = X_S1S2 * g2.findNearestPoint(X_S2S1 * centroid, inside, normal);
        if (!inside) continue;
        const SimTK::Vec3 d = centroid - nearest;  // into surface 2: the push on surface 2
        const double x = d.norm();
        if (x <= 0.0) continue;
        // Between two meshes each spring of the foundation stands on its own surface and pushes
        // along that surface's normal: where a curved object meets a pad edge the force leans with
        // the object's surface, as for rigid bodies, instead of along whichever pad face happens to
        // be nearest to the spring.
        SimTK::Vec3 n = d / x;
        if (mesh_pair) {
          const SimTK::Vec3 own = mesh.getFaceNormal(f);
          if (SimTK::dot(own, n) <= 0.0) continue;  // a face turned away from the contact
          n = own;
        }
        springs.push_back({0.5 * (centroid + nearest), n, x, mesh.getFaceArea(f)});
      }
    }
    if (Mesh::isInstance(g2)) {
      const Mesh& mesh = Mesh::getAs(g2);
      for (int f : contact.getSurface2Faces()) {
        const SimTK::Vec3 centroid = X_S1S2 * mesh.findCentroid(f);
        bool inside = false;
        SimTK::UnitVec3 normal;
        const SimTK::Vec3 nearest = g1.findNearestPoint(centroid, inside, normal);
        if (!inside) continue;
        const SimTK::Vec3 d = nearest - centroid;  // out of surface 1 toward surface 2's side
        const double x = d.norm();
        if (x <= 0.0) continue;
        SimTK::Vec3 n = d / x;
        if (mesh_pair) {
          const SimTK::Vec3 own = -(X_S1S2.R() * mesh.getFaceNormal(f));
          if (SimTK::dot(own, n) <= 0.0) continue;
          n = own;
        }
        springs.push_back({0.5 * (centroid + nearest), n, x, mesh.getFaceArea(f)});
      }
    }
    if (springs.empty()) {
      out.clear();
      return;
    }
    SimTK::Vec3 origin(0);
    double area = 0.0;
    for (const Spring& sp : springs) {
      origin += sp.area * sp.point;
      area += sp.area;
    }
    origin /= area;
    SimTK::Vec3 force(0), moment(0);
    double energy = 0.0, power = 0.0, normal_total = 0.0;
    const SimTK::Vec3& w = V_S1S2[0];
    const SimTK::Vec3& v0 = V_S1S2[1];
    for (const Spring& sp : springs) {
      // Velocity of surface 2's material at the spring relative to surface 1.
      const SimTK::Vec3 v = v0 + w % (sp.point - X_S1S2.p());
      const double xdot = -SimTK::dot(v, sp.n);  // penetration rate
      const double fk = K * sp.area * sp.x;
      const double fn = fk * (1.0 + c * xdot);
      if (fn <= 0.0) continue;  // separating faster than the material recovers
      normal_total += fn;
      const SimTK::Vec3 vt_vec = v - SimTK::dot(v, sp.n) * sp.n;
      const double slip = vt_vec.norm();
      const SimTK::Vec3 friction = (-mu * fn / std::sqrt(slip * slip + vt * vt)) * vt_vec;
      const SimTK::Vec3 f = fn * sp.n + friction;
      force += f;
      moment += (sp.point - origin) % f;
      energy += 0.5 * fk * sp.x;
      power += fk * c * xdot * xdot + mu * fn * slip * slip / std::sqrt(slip * slip + vt * vt);
    }
    if (rolling_ > 0.0) {
      // Without it nothing but the integrator stops a bottle circling on its rim.
      const double normal = normal_total;
      const double wt = vt / 0.05;
      const double wn = w.norm();
      moment -= (rolling_ * normal / std::sqrt(wn * wn + wt * wt)) * w;
      power += rolling_ * normal * wn * wn / std::sqrt(wn * wn + wt * wt);
    }
    out.setTo(contact.getContactId(), origin, SimTK::SpatialVec(moment, force), energy, power);
  }

 private:
  double rolling_ = 0.0;

  void calcContactPatch(const SimTK::State&, const SimTK::Contact&, const SimTK::SpatialVec&,
                        SimTK::ContactPatch& patch) const override {
    patch.clear();  // per-element details are not provided
  }
};

struct Body {
  BodyInfo info;
  SimTK::MobilizedBody mobod;
};

enum class ArmMode { kPosition, kVelocity };

class SimbodyBackend;

// The joint and finger drives, evaluated by Simbody inside every force realization.
class DriveForce : public SimTK::Force::Custom::Implementation {
 public:
  explicit DriveForce(const SimbodyBackend* owner) : owner_(owner) {}
  void calcForce(const SimTK::State& state, SimTK::Vector_<SimTK::SpatialVec>& body_forces,
                 SimTK::Vector_<SimTK::Vec3>& particle_forces,
                 SimTK::Vector& mobility_forces) const override;
  SimTK::Real calcPotentialEnergy(const SimTK::State&) const override { return 0.0; }

 private:
  const SimbodyBackend* owner_;
};

class SimbodyBackend final : public BackendBodies {
 public:
  SimbodyBackend(const sim::BackendSetup& setup, const SimbodyOptions& options);
  SimbodyBackend(const SimbodyBackend&) = delete;
  SimbodyBackend& operator=(const SimbodyBackend&) = delete;

  std::string name() const override { return "simbody"; }
  sim::Capabilities capabilities() const override {
    sim::Capabilities c;
    c.contact_forces = true;
    c.rolling_friction = options_.linear_friction && cfg_.rolling_friction > 0.0;
    c.mesh_mesh_contact = true;
    std::ostringstream s;
    s << "Simbody CPodes (BDF, Newton), accuracy " << options_.accuracy
      << ", variable step <= " << options_.max_step << " s";
    c.integrator = s.str();
    return c;
  }

  void step(double duration) override;
  double time() const override { return static_cast<double>(steps_) * dt_; }
  double time_step() const override { return dt_; }

  Pose body_pose(BodyHandle h) const override {
    return from_transform(body(h).mobod.getBodyTransform(state()));
  }
  Eigen::Vector3d body_linear_velocity(BodyHandle h) const override {
    return from_vec3(body(h).mobod.getBodyOriginVelocity(state()));
  }
  Eigen::Vector3d body_angular_velocity(BodyHandle h) const override {
    return from_vec3(body(h).mobod.getBodyAngularVelocity(state()));
  }
  void set_object_pose(int i, const Pose& T) override;

  sim::ArmJoints joint_positions() const override;
  sim::ArmJoints joint_velocities() const override;
  void command_joint_positions(const sim::ArmJoints& q) override;
  void command_joint_velocities(const sim::ArmJoints& dq) override;
  void set_joint_positions(const sim::ArmJoints& q) override;
  void command_gripper(const sim::GripperCommand& c) override;
  double gripper_width() const override {
    require_robot();
    return sliders_[0].getOneQ(state(), 0) + sliders_[1].getOneQ(state(), 0);
  }
  void apply_object_wrench(int i, const Eigen::Vector3d& force,
                           const Eigen::Vector3d& torque) override;
  void inject_nan_velocity(int i) override;
  const std::vector<sim::Contact>& contacts() const override;
  // Simbody has no sleeping bodies: every object is always integrated.
  void wake_objects() override {}

  SimbodyStatistics statistics() const {
    SimbodyStatistics st = raw_statistics();
    st.steps_taken += stats_base_.steps_taken;
    st.steps_attempted += stats_base_.steps_attempted;
    st.realizations += stats_base_.realizations;
    st.error_test_failures += stats_base_.error_test_failures;
    st.convergence_failures += stats_base_.convergence_failures;
    st.newton_iterations += stats_base_.newton_iterations;
    return st;
  }

  /// Drive forces for the state (called by DriveForce).
  void compute_drives(const SimTK::State& s, SimTK::Vector& mobility_forces) const;
  /// External object wrenches of this step() call (called by DriveForce).
  void apply_wrenches(const SimTK::State& s, SimTK::Vector_<SimTK::SpatialVec>& body_forces) const;

 private:
  BodyHandle add_body(BodyKind kind, const std::string& name, int index,
                      const SimTK::MobilizedBody& mobod);
  void build_objects(const sim::Scene& scene, const ObjectCatalog& catalog);
  void build_robot();
  void place_robot(SimTK::State& s, const sim::ArmJoints& q, double finger_opening);
  const Body& body(BodyHandle h) const {
    if (h < 0 || h >= static_cast<int>(bodies_.size()))
      throw InputError("body handle " + std::to_string(h) + " out of range");
    return bodies_[h];
  }
  const SimTK::State& state() const { return integ_->getState(); }
  void restart(const SimTK::State& s);
  void fail(const std::string& why);
  void check_health();
  SimTK::ContactMaterial material(double friction) const {
    return SimTK::ContactMaterial(options_.stiffness, options_.dissipation, friction, friction,
                                  0.0);
  }

  sim::BackendSetup setup_;
  SimbodyOptions options_;
  PhysicsConfig cfg_;
  double dt_ = 0.001;
  long steps_ = 0;
  double object_friction_ =
      1.0;  // per-material coefficients whose harmonic means give the pair values
  double table_friction_ = 1.0;

  SimTK::MultibodySystem system_;
  SimTK::SimbodyMatterSubsystem matter_;
  SimTK::GeneralForceSubsystem forces_;
  SimTK::ContactTrackerSubsystem tracker_;
  SimTK::CompliantContactSubsystem contact_;
  SimTK::Force::Gravity gravity_;
  SimTK::ContactCliqueId robot_clique_;
  std::unique_ptr<SimTK::CPodesIntegrator> integ_;

  std::vector<Body> bodies_;
  std::map<int, BodyHandle> handle_of_mobod_;  // MobilizedBodyIndex -> handle
  std::vector<SimTK::MobilizedBody::Free> objects_;

  // Robot.
  std::array<SimTK::MobilizedBody::Pin, 7> pins_;
  std::array<SimTK::MobilizedBody::Slider, 2> sliders_;
  sim::ArmJoints damping_ = sim::ArmJoints::Zero();  // servo damping (N m s/rad)
  ArmMode arm_mode_ = ArmMode::kPosition;
  sim::ArmJoints q_target_ = sim::ArmJoints::Zero();
  sim::ArmJoints dq_target_ = sim::ArmJoints::Zero();
  sim::GripperCommand gripper_;
  double finger_damping_ = 0.0;  // N s/m, critical for kFingerStiffness and the finger mass
  std::array<double, 2> finger_start_{};  // finger positions when the gripper command was given
  double gripper_time_ = 0.0;             // time of the gripper command
  // External wrenches (force, torque; world) per object for the current step() call.
  sim::ObjectWrenches wrenches_;

  // The integrator's own counters (reset by some of its initialize() calls).
  SimbodyStatistics raw_statistics() const {
    SimbodyStatistics st;
    if (!integ_initialized_) return st;  // the counters assert before the first initialize()
    st.steps_taken = integ_->getNumStepsTaken();
    st.steps_attempted = integ_->getNumStepsAttempted();
    st.realizations = integ_->getNumRealizations();
    st.error_test_failures = integ_->getNumErrorTestFailures();
    st.convergence_failures = integ_->getNumConvergenceTestFailures();
    st.newton_iterations = integ_->getNumIterations();
    return st;
  }
  bool integ_initialized_ = false;
  SimbodyStatistics stats_base_;  // statistics() = stats_base_ + raw_statistics()

  mutable std::vector<sim::Contact> contacts_;
  mutable bool contacts_valid_ = true;  // empty before the first step
};

void DriveForce::calcForce(const SimTK::State& state,
                           SimTK::Vector_<SimTK::SpatialVec>& body_forces,
                           SimTK::Vector_<SimTK::Vec3>&, SimTK::Vector& mobility_forces) const {
  owner_->compute_drives(state, mobility_forces);
  owner_->apply_wrenches(state, body_forces);
}

SimbodyBackend::SimbodyBackend(const sim::BackendSetup& setup, const SimbodyOptions& options)
    : BackendBodies(setup.robot),
      setup_(setup),
      options_(options),
      cfg_(setup.physics),
      matter_(system_),
      forces_(system_),
      tracker_(system_),
      contact_(system_, tracker_),
      gravity_(forces_, matter_, -SimTK::ZAxis, kGravity) {
  if (!setup.scene || !setup.catalog)
    throw InputError("physics backend: setup needs a scene and a catalog");
  dt_ = cfg_.time_step;
  if (!(dt_ > 0.0) || !std::isfinite(dt_))
    throw ConfigError("physics.time_step: must be positive, got " + std::to_string(dt_));
  if (!(options_.accuracy > 0.0) || !(options_.stiffness > 0.0) || !(options_.dissipation >= 0.0) ||
      !(options_.transition_velocity > 0.0) || !(options_.thickness > 0.0) ||
      !(options_.max_step > 0.0) || !(options_.object_max_edge > 0.0) ||
      !(options_.pad_max_edge > 0.0))
    throw ConfigError(
        "simbody options: accuracy, stiffness, transition velocity, thickness, max step and "
        "mesh edge lengths must be positive, dissipation >= 0");
  // Simbody combines the friction of two materials as their harmonic mean 2 a b / (a + b); objects
  // and robot get physics.friction, the table the value whose mean with it is
  // physics.table_friction.
  object_friction_ = cfg_.friction;
  const double tf = cfg_.table_friction;
  if (tf == 0.0) {
    table_friction_ = 0.0;
  } else if (2.0 * object_friction_ > tf) {
    table_friction_ = tf * object_friction_ / (2.0 * object_friction_ - tf);
  } else {
    throw ConfigError(
        "physics.table_friction = " + std::to_string(tf) +
        ": the Simbody backend combines friction coefficients as harmonic means and needs "
        "table_friction < 2 * physics.friction (" +
        std::to_string(2.0 * object_friction_) + ")");
  }
  contact_.setTransitionVelocity(options_.transition_velocity);
  if (options_.local_mesh_tracker)
    tracker_.adoptContactTracker(new LocalMeshMeshTracker(options_.flat_mesh_trees));
  if (options_.flat_half_space_tracker)
    tracker_.adoptContactTracker(new FlatHalfSpaceMeshTracker());
  if (options_.linear_friction)
    contact_.adoptForceGenerator(new FoundationContactForce(cfg_.rolling_friction));

  // Table: Ground's half-space x > 0 rotated by +pi/2 about y occupies z < 0, outward normal +z.
  table_ = add_body(BodyKind::kTable, "table", -1, matter_.Ground());
  matter_.Ground().updBody().addContactSurface(
      SimTK::Transform(SimTK::Rotation(SimTK::Pi / 2, SimTK::YAxis), SimTK::Vec3(0)),
      SimTK::ContactSurface(SimTK::ContactGeometry::HalfSpace(), material(table_friction_),
                            options_.thickness));

  build_objects(*setup.scene, *setup.catalog);
  if (model_) build_robot();
  // Joint and finger drives (with a robot) and external object wrenches.
  SimTK::Force::Custom(forces_, new DriveForce(this));

  SimTK::State s = system_.realizeTopology();
  for (std::size_t k = 0; k < bodies_.size(); ++k)
    handle_of_mobod_[static_cast<int>(bodies_[k].mobod.getMobilizedBodyIndex())] =
        static_cast<BodyHandle>(k);
  system_.realizeModel(s);
  for (std::size_t i = 0; i < objects_.size(); ++i) {
    objects_[i].setQToFitTransform(s, to_transform(setup.scene->objects[i].T_world_object));
    objects_[i].setUToFitVelocity(s, SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0)));
  }
  if (model_) {
    const robot::HandGeometry& hg = model_->description().hand;
    gripper_.width = std::clamp(setup.initial_gripper_width, 0.0, 2.0 * hg.finger_travel);
    gripper_.speed = 0.05;
    gripper_.max_force = 20.0;
    place_robot(s, setup.initial_joints, 0.5 * gripper_.width);
    finger_damping_ =
        2.0 * std::sqrt(kFingerStiffness * model_->description().inertial("finger").mass);
    // Servo damping from the joint-space inertia at the start configuration.
    system_.realize(s, SimTK::Stage::Position);
    SimTK::Matrix M;
    matter_.calcM(s, M);
    for (int i = 0; i < 7; ++i) {
      const int u = static_cast<int>(pins_[i].getFirstUIndex(s));
      damping_[i] = kArmVelocityBandwidth * std::max(kArmMinInertia, M(u, u));
    }
  }

  integ_ =
      std::make_unique<SimTK::CPodesIntegrator>(system_, SimTK::CPodes::BDF, SimTK::CPodes::Newton);
  integ_->setAccuracy(options_.accuracy);
  integ_->setMaximumStepSize(options_.max_step);
  // Stop exactly at every step() end: commands change there, and the next interval must start from
  // a state integrated with the previous commands only.
  integ_->setAllowInterpolation(false);
  // CPodes returns (and prints "mxstep steps taken before reaching tout") after 500 internal steps
  // by default; step() resumes after such a return, so the limit only sets how often it may
  // return. kInternalStepLimit keeps long step() calls quiet; kMaxInternalSteps bounds one call.
  integ_->setInternalStepLimit(kInternalStepLimit);
  restart(s);
}

BodyHandle SimbodyBackend::add_body(BodyKind kind, const std::string& name, int index,
                                    const SimTK::MobilizedBody& mobod) {
  Body b;
  b.info.handle = static_cast<BodyHandle>(bodies_.size());
  b.info.kind = kind;
  b.info.name = name;
  b.info.index = index;
  b.mobod = mobod;
  bodies_.push_back(b);
  infos_.push_back(b.info);
  return b.info.handle;
}

void SimbodyBackend::build_objects(const sim::Scene& scene, const ObjectCatalog& catalog) {
  std::map<std::string, SimTK::ContactGeometry::TriangleMesh> geometry;
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const auto& so = scene.objects[i];
    const ObjectInfo& info = catalog.get(so.id);
    const std::string what = "object " + std::to_string(i) + " (" + so.id + ")";
    auto it = geometry.find(so.id);
    if (it == geometry.end()) {
      const TriangleMesh refined =
          refine_mesh(catalog.collision_mesh(so.id), options_.object_max_edge, options_.max_faces);
      it = geometry.emplace(so.id, to_contact_mesh(refined, what + " collision mesh")).first;
    }
    SimTK::Body::Rigid rigid(mass_properties(info.mass, info.com, info.inertia, what));
    rigid.addContactSurface(
        SimTK::Transform(),
        SimTK::ContactSurface(it->second, material(object_friction_), options_.thickness));
    SimTK::MobilizedBody::Free free(matter_.Ground(), SimTK::Transform(), rigid,
                                    SimTK::Transform());
    objects_.push_back(free);
    object_bodies_.push_back(add_body(BodyKind::kObject, so.id, static_cast<int>(i), free));
  }
}

void SimbodyBackend::build_robot() {
  const robot::PandaModel& model = *model_;
  const robot::RobotDescription& d = model.description();
  const robot::JointLimits& lim = model.limits();
  const robot::HandGeometry& hg = d.hand;
  robot_clique_ = SimTK::ContactSurface::createNewContactClique();
  const SimTK::ContactMaterial robot_material = material(object_friction_);
  auto surface = [&](const TriangleMesh& mesh, const std::string& what) {
    SimTK::ContactSurface s(to_contact_mesh(mesh, what), robot_material, options_.thickness);
    s.joinClique(robot_clique_);
    return s;
  };

  // Link frames at q = 0: with F = T_{i-1,i}(0) and M = the link frame, each Pin angle is q_i.
  const std::array<Pose, 8> frames0 = model.link_poses(sim::ArmJoints::Zero());
  static const char* kLinkNames[7] = {"link1", "link2", "link3", "link4",
                                      "link5", "link6", "link7"};
  // Collision capsules from a link's joint origin to the next joint origin (as the ODE backend);
  // link 1 (the base column) gets none.
  // Radii from the robot description (largest capsule per link); link 1 has none here.
  std::array<double, 7> link_radius{};
  for (int i = 1; i < 7; ++i) link_radius[i] = d.link_radius(kLinkNames[i]);
  SimTK::MobilizedBody parent = matter_.Ground();
  for (int i = 0; i < 7; ++i) {
    const robot::LinkInertial& li = d.inertial(kLinkNames[i]);
    SimTK::Body::Rigid rigid(
        mass_properties(li.mass, li.com, li.inertia, std::string("robot ") + kLinkNames[i]));
    if (link_radius[i] > 0.0) {
      const Eigen::Vector3d end = (frames0[i].inverse() * frames0[i + 1]).translation();
      const double len = end.norm();
      Pose T_link_geom = Pose::Identity();
      if (len > 1e-9)
        T_link_geom.linear() =
            Eigen::Quaternion<double>::FromTwoVectors(Eigen::Vector3d::UnitZ(), end / len)
                .toRotationMatrix();
      rigid.addContactSurface(
          to_transform(T_link_geom),
          surface(capsule_mesh(link_radius[i], len), std::string("robot ") + kLinkNames[i]));
    }
    const Pose X_PF = i == 0 ? frames0[0] : Pose(frames0[i - 1].inverse() * frames0[i]);
    pins_[i] = SimTK::MobilizedBody::Pin(parent, to_transform(X_PF), rigid, SimTK::Transform());
    gravity_.setDefaultBodyIsExcluded(pins_[i].getMobilizedBodyIndex(), true);
    SimTK::Force::MobilityLinearStop(forces_, pins_[i], SimTK::MobilizerQIndex(0), kStopStiffness,
                                     kStopDissipation, lim.lower[i], lim.upper[i]);
    link_bodies_[i] =
        add_body(BodyKind::kLink, std::string("panda_") + kLinkNames[i], i + 1, pins_[i]);
    parent = pins_[i];
  }

  // Hand: welded to link 7. The palm block spans the hand frame from the flange (z = 0) to
  // z = palm_size.z; the D435 on its bracket is a box on the +x face (the boxes of the ODE backend
  // and of grasp::HandModel).
  const Pose T_link7_hand = frames0[6].inverse() * frames0[7] * d.T_flange_hand;
  {
    const robot::LinkInertial& hi = d.inertial("hand");
    SimTK::Body::Rigid rigid(mass_properties(hi.mass, hi.com, hi.inertia, "robot hand"));
    rigid.addContactSurface(
        SimTK::Transform(),
        surface(refine_mesh(box_mesh(hg.palm_size, Eigen::Vector3d(0, 0, 0.5 * hg.palm_size.z())),
                            options_.object_max_edge, options_.max_faces),
                "robot palm"));
    const Eigen::Vector3d camera = d.T_hand_camera.translation() + Eigen::Vector3d(0, 0, -0.013);
    rigid.addContactSurface(
        SimTK::Transform(),
        surface(refine_mesh(box_mesh(Eigen::Vector3d(0.025, 0.09, 0.03), camera),
                            options_.object_max_edge, options_.max_faces),
                "robot camera"));
    SimTK::MobilizedBody::Weld hand(pins_[6], to_transform(T_link7_hand), rigid,
                                    SimTK::Transform());
    gravity_.setDefaultBodyIsExcluded(hand.getMobilizedBodyIndex(), true);
    hand_ = add_body(BodyKind::kHand, "panda_hand", -1, hand);
  }

  // Fingers: slider F frames on the hand with x along the finger's opening direction (+y of the
  // finger frame); M = the finger frame turned so that its +y is the slider axis. Slider q =
  // opening per finger.
  const robot::LinkInertial& fi = d.inertial("finger");
  const Pose R_x_to_y = rot_z(M_PI / 2);
  const double pad_bottom = hg.pad_center_z - 0.5 * hg.pad_size.z();
  const TriangleMesh pad =
      refine_mesh(box_mesh(hg.pad_size, Eigen::Vector3d(0, 0.5 * hg.pad_size.y(), hg.pad_center_z)),
                  options_.pad_max_edge, options_.max_faces);
  // Finger body above the pad, its inner face 2 mm behind the pad's so that only the pads grip.
  const TriangleMesh finger_block =
      refine_mesh(box_mesh(Eigen::Vector3d(hg.pad_size.x() + 0.003, hg.pad_size.y(), pad_bottom),
                           Eigen::Vector3d(0, 0.002 + 0.5 * hg.pad_size.y(), 0.5 * pad_bottom)),
                  options_.object_max_edge, options_.max_faces);
  SimTK::MobilizedBody hand_mobod = bodies_[hand_].mobod;  // a handle to the same body
  for (int f = 0; f < 2; ++f) {
    SimTK::Body::Rigid rigid(mass_properties(fi.mass, fi.com, fi.inertia, "robot finger"));
    rigid.addContactSurface(SimTK::Transform(), surface(pad, "robot finger pad"));
    rigid.addContactSurface(SimTK::Transform(), surface(finger_block, "robot finger"));
    const Pose X_hand_F = translation(Eigen::Vector3d(0, 0, hg.finger_origin_z)) *
                          rot_z(f == 0 ? 0.0 : M_PI) * R_x_to_y;
    sliders_[f] = SimTK::MobilizedBody::Slider(hand_mobod, to_transform(X_hand_F), rigid,
                                               to_transform(R_x_to_y));
    gravity_.setDefaultBodyIsExcluded(sliders_[f].getMobilizedBodyIndex(), true);
    SimTK::Force::MobilityLinearStop(forces_, sliders_[f], SimTK::MobilizerQIndex(0),
                                     kFingerStopStiffness, kFingerStopDissipation, 0.0,
                                     hg.finger_travel);
    fingers_[f] = add_body(BodyKind::kFinger, f == 0 ? "panda_leftfinger" : "panda_rightfinger", f,
                           sliders_[f]);
  }
}

void SimbodyBackend::place_robot(SimTK::State& s, const sim::ArmJoints& q, double finger_opening) {
  for (int i = 0; i < 7; ++i) {
    pins_[i].setOneQ(s, 0, q[i]);
    pins_[i].setOneU(s, 0, 0.0);
  }
  const double p = std::clamp(finger_opening, 0.0, model_->description().hand.finger_travel);
  for (int f = 0; f < 2; ++f) {
    sliders_[f].setOneQ(s, 0, p);
    sliders_[f].setOneU(s, 0, 0.0);
  }
  arm_mode_ = ArmMode::kPosition;
  q_target_ = model_->clamp_to_limits(q);
  dq_target_.setZero();
  finger_start_ = {p, p};
  gripper_time_ = s.getTime();
}

void SimbodyBackend::restart(const SimTK::State& s) {
  const SimbodyStatistics before = statistics();
  try {
    integ_->initialize(s);
    integ_initialized_ = true;
    const SimbodyStatistics raw = raw_statistics();
    stats_base_.steps_taken = before.steps_taken - raw.steps_taken;
    stats_base_.steps_attempted = before.steps_attempted - raw.steps_attempted;
    stats_base_.realizations = before.realizations - raw.realizations;
    stats_base_.error_test_failures = before.error_test_failures - raw.error_test_failures;
    stats_base_.convergence_failures = before.convergence_failures - raw.convergence_failures;
    stats_base_.newton_iterations = before.newton_iterations - raw.newton_iterations;
    system_.realize(integ_->getState(), SimTK::Stage::Acceleration);
  } catch (const std::exception& e) {
    fail(std::string("simbody: cannot initialize the integrator: ") + e.what());
  }
}

void SimbodyBackend::set_object_pose(int i, const Pose& T) {
  if (!is_valid_pose(T))
    throw InputError("set_object_pose: object " + std::to_string(i) + ": invalid pose");
  object_body(i);  // range check
  SimTK::State s = integ_->getState();
  objects_[i].setQToFitTransform(s, to_transform(T));
  objects_[i].setUToFitVelocity(s, SimTK::SpatialVec(SimTK::Vec3(0), SimTK::Vec3(0)));
  restart(s);
}

void SimbodyBackend::apply_object_wrench(int i, const Eigen::Vector3d& force,
                                         const Eigen::Vector3d& torque) {
  object_body(i);  // range check
  wrenches_.add(i, force, torque);
  // The force is a discontinuity: CPodes' multistep history must not reach across it.
  restart(integ_->getState());
}

void SimbodyBackend::apply_wrenches(const SimTK::State& s,
                                    SimTK::Vector_<SimTK::SpatialVec>& body_forces) const {
  for (const auto& [i, w] : wrenches_.by_object()) {
    // The object frame is its COM frame: the force acts at the body origin.
    objects_[i].applyForceToBodyPoint(s, SimTK::Vec3(0), to_vec3(w.first), body_forces);
    objects_[i].applyBodyTorque(s, to_vec3(w.second), body_forces);
  }
}

void SimbodyBackend::inject_nan_velocity(int i) {
  object_body(i);  // range check
  SimTK::State s = integ_->getState();
  const SimTK::Vec3 nan(std::numeric_limits<double>::quiet_NaN());
  try {
    objects_[i].setUToFitVelocity(s, SimTK::SpatialVec(nan, nan));
    restart(s);  // Simbody may already refuse the state here
  } catch (const PhysicsError&) {
    // restart() marked the backend unhealthy; the next step() throws.
  } catch (const std::exception& e) {
    health_ = std::string("simbody: non-finite state injected: ") + e.what();
  }
}

sim::ArmJoints SimbodyBackend::joint_positions() const {
  require_robot();
  sim::ArmJoints q;
  for (int i = 0; i < 7; ++i) q[i] = pins_[i].getOneQ(state(), 0);
  return q;
}

sim::ArmJoints SimbodyBackend::joint_velocities() const {
  require_robot();
  sim::ArmJoints dq;
  for (int i = 0; i < 7; ++i) dq[i] = pins_[i].getOneU(state(), 0);
  return dq;
}

void SimbodyBackend::command_joint_positions(const sim::ArmJoints& q) {
  require_robot();
  if (!q.allFinite()) throw InputError("command_joint_positions: non-finite joint target");
  arm_mode_ = ArmMode::kPosition;
  q_target_ = model_->clamp_to_limits(q);
}

void SimbodyBackend::command_joint_velocities(const sim::ArmJoints& dq) {
  require_robot();
  if (!dq.allFinite()) throw InputError("command_joint_velocities: non-finite joint velocity");
  arm_mode_ = ArmMode::kVelocity;
  dq_target_ = dq;
}

void SimbodyBackend::set_joint_positions(const sim::ArmJoints& q) {
  require_robot();
  if (!q.allFinite() || !model_->within_limits(q, 1e-9))
    throw InputError("set_joint_positions: configuration outside the joint limits");
  SimTK::State s = integ_->getState();
  place_robot(s, q, 0.5 * gripper_width());
  restart(s);
}

void SimbodyBackend::command_gripper(const sim::GripperCommand& c) {
  require_robot();
  if (!std::isfinite(c.width) || !std::isfinite(c.speed) || !std::isfinite(c.max_force) ||
      c.speed <= 0 || c.max_force < 0)
    throw InputError("command_gripper: width, speed (> 0) and max_force (>= 0) must be finite");
  gripper_ = c;
  for (int f = 0; f < 2; ++f) finger_start_[f] = sliders_[f].getOneQ(state(), 0);
  gripper_time_ = integ_->getTime();
}

// Largest speed toward a limit `d` away (negative d: beyond it, drive back).
double toward_limit(double d, double gain, double brake) {
  if (d <= 0.0) return gain * d;
  return std::min(gain * d, std::sqrt(2.0 * brake * d));
}

void SimbodyBackend::compute_drives(const SimTK::State& s, SimTK::Vector& mobility_forces) const {
  if (!model_) return;
  const robot::JointLimits& lim = model_->limits();
  for (int i = 0; i < 7; ++i) {
    const double q = pins_[i].getOneQ(s, 0);
    const double v = pins_[i].getOneU(s, 0);
    double vd =
        arm_mode_ == ArmMode::kPosition ? kArmPositionGain * (q_target_[i] - q) : dq_target_[i];
    vd = std::clamp(vd, -lim.velocity[i], lim.velocity[i]);
    vd = std::min(vd, toward_limit(lim.upper[i] - q, kLimitGain, kLimitBrake));
    vd = std::max(vd, -toward_limit(q - lim.lower[i], kLimitGain, kLimitBrake));
    const double tmax = lim.torque[i];
    const double tau = tmax * std::tanh(damping_[i] * (vd - v) / tmax);
    pins_[i].applyOneMobilityForce(s, 0, tau, mobility_forces);
  }
  const robot::HandGeometry& hg = model_->description().hand;
  const double target = 0.5 * std::clamp(gripper_.width, 0.0, 2.0 * hg.finger_travel);
  const double speed = std::min(gripper_.speed, hg.finger_velocity);
  const double fmax = gripper_.max_force;
  if (fmax <= 0.0) return;
  const double elapsed = std::max(0.0, s.getTime() - gripper_time_);
  for (int f = 0; f < 2; ++f) {
    const double dist = target - finger_start_[f];
    double p_ref = target, v_ref = 0.0;
    if (speed * elapsed < std::abs(dist)) {
      v_ref = dist > 0 ? speed : -speed;
      p_ref = finger_start_[f] + v_ref * elapsed;
    }
    const double p = sliders_[f].getOneQ(s, 0);
    const double v = sliders_[f].getOneU(s, 0);
    const double pd = kFingerStiffness * (p_ref - p) + finger_damping_ * (v_ref - v);
    sliders_[f].applyOneMobilityForce(s, 0, fmax * std::tanh(pd / fmax), mobility_forces);
  }
}

void SimbodyBackend::fail(const std::string& why) {
  health_ = why;
  wrenches_.clear();
  throw PhysicsError(health_);
}

void SimbodyBackend::check_health() {
  const SimTK::State& s = state();
  for (const Body& b : bodies_) {
    if (b.info.kind == BodyKind::kTable) continue;
    const SimTK::Transform X = b.mobod.getBodyTransform(s);
    const Eigen::Vector3d p = from_vec3(X.p());
    const Eigen::Vector3d v = from_vec3(b.mobod.getBodyOriginVelocity(s));
    const Eigen::Vector3d w = from_vec3(b.mobod.getBodyAngularVelocity(s));
    bool finite_r = true;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) finite_r = finite_r && std::isfinite(X.R().asMat33()(r, c));
    std::ostringstream why;
    if (!p.allFinite() || !v.allFinite() || !w.allFinite() || !finite_r)
      why << "non-finite state";
    else if (p.norm() > setup_.max_distance)
      why << "position " << p.norm() << " m from the origin, beyond " << setup_.max_distance
          << " m";
    else if (v.norm() > setup_.max_speed)
      why << "speed " << v.norm() << " m/s beyond " << setup_.max_speed << " m/s";
    else if (w.norm() > setup_.max_angular_speed)
      why << "angular speed " << w.norm() << " rad/s beyond " << setup_.max_angular_speed
          << " rad/s";
    else
      continue;
    std::ostringstream msg;
    msg << "simbody: blow-up at t = " << time() << " s: body '" << b.info.name
        << "': " << why.str();
    fail(msg.str());
  }
}

void SimbodyBackend::step(double duration) {
  if (!health_.empty()) throw PhysicsError(health_ + " (the simulation cannot continue)");
  if (!std::isfinite(duration) || duration < 0.0)
    throw InputError("step: duration must be finite and >= 0");
  long n = std::lround(duration / dt_);
  if (n == 0 && duration > 0.0) n = 1;
  if (n == 0) return;
  const long target = steps_ + n;
  const double t_end = static_cast<double>(target) * dt_;
  try {
    const long steps0 = integ_->getNumStepsAttempted();
    while (true) {
      const SimTK::Integrator::SuccessfulStepStatus status = integ_->stepTo(t_end);
      if (integ_->isSimulationOver()) {
        fail(
            "simbody: the integrator stopped at t = " + std::to_string(integ_->getTime()) +
            " s: " + SimTK::Integrator::getTerminationReasonString(integ_->getTerminationReason()));
      }
      if (status == SimTK::Integrator::ReachedReportTime || integ_->getTime() >= t_end) break;
      const long taken = integ_->getNumStepsAttempted() - steps0;
      if (taken > kMaxInternalSteps) {
        std::ostringstream msg;
        msg << "simbody: the integration stalled at t = " << integ_->getTime() << " s: " << taken
            << " internal steps in this step() call (last step "
            << integ_->getPreviousStepSizeTaken() << " s)";
        fail(msg.str());
      }
    }
  } catch (const PhysicsError&) {
    throw;
  } catch (const std::exception& e) {
    fail("simbody: integration failed at t = " + std::to_string(integ_->getTime()) +
         " s: " + e.what());
  }
  steps_ = target;
  contacts_valid_ = false;
  const bool had_wrenches = !wrenches_.empty();
  wrenches_.clear();
  check_health();
  if (had_wrenches) restart(integ_->getState());  // the wrenches end here: a discontinuity
}

const std::vector<sim::Contact>& SimbodyBackend::contacts() const {
  if (contacts_valid_) return contacts_;
  contacts_.clear();
  const SimTK::State& s = state();
  system_.realize(s, SimTK::Stage::Velocity);
  const SimTK::ContactSnapshot& snapshot = tracker_.getActiveContacts(s);
  const int n = contact_.getNumContactForces(s);
  for (int k = 0; k < n; ++k) {
    const SimTK::ContactForce& cf = contact_.getContactForce(s, k);
    const SimTK::Contact& c = snapshot.getContactById(cf.getContactId());
    const SimTK::ContactSurfaceIndex s1 = c.getSurface1(), s2 = c.getSurface2();
    const SimTK::MobilizedBody& m1 = tracker_.getMobilizedBody(s1);
    const SimTK::MobilizedBody& m2 = tracker_.getMobilizedBody(s2);
    const BodyHandle h1 = handle_of_mobod_.at(static_cast<int>(m1.getMobilizedBodyIndex()));
    const BodyHandle h2 = handle_of_mobod_.at(static_cast<int>(m2.getMobilizedBodyIndex()));
    if (h1 == h2) continue;
    const SimTK::Transform X_G1 = m1.getBodyTransform(s) * tracker_.getContactSurfaceTransform(s1);
    const SimTK::Transform X_G2 = m2.getBodyTransform(s) * tracker_.getContactSurfaceTransform(s2);
    const SimTK::ContactGeometry& g1 = tracker_.getContactSurface(s1).getShape();
    const SimTK::ContactGeometry& g2 = tracker_.getContactSurface(s2).getShape();
    // Normal from surface 1 toward surface 2: a half-space's outward normal, else the area-weighted
    // outward normals of the faces inside the other surface (surface 1's minus surface 2's).
    Eigen::Vector3d n12 = Eigen::Vector3d::Zero();
    double depth = 0.0;
    using HalfSpace = SimTK::ContactGeometry::HalfSpace;
    using Mesh = SimTK::ContactGeometry::TriangleMesh;
    if (HalfSpace::isInstance(g1)) n12 = from_vec3(X_G1.R() * HalfSpace::getAs(g1).getNormal());
    if (HalfSpace::isInstance(g2)) n12 = -from_vec3(X_G2.R() * HalfSpace::getAs(g2).getNormal());
    if (SimTK::TriangleMeshContact::isInstance(c)) {
      const SimTK::TriangleMeshContact& tc = SimTK::TriangleMeshContact::getAs(c);
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      auto accumulate = [&](const SimTK::ContactGeometry& g, const std::set<int>& faces,
                            const SimTK::Transform& X_G, const SimTK::ContactGeometry& other,
                            const SimTK::Transform& X_Go, double sign) {
        if (!Mesh::isInstance(g)) return;
        const Mesh& mesh = Mesh::getAs(g);
        const SimTK::Transform X_oG = ~X_Go;
        const std::size_t stride = std::max<std::size_t>(1, faces.size() / 64);
        std::size_t idx = 0;
        for (int f : faces) {
          sum += sign * mesh.getFaceArea(f) * from_vec3(X_G.R() * mesh.getFaceNormal(f));
          if (idx++ % stride != 0) continue;
          const SimTK::Vec3 p_G = X_G * mesh.findCentroid(f);
          bool inside = false;
          SimTK::UnitVec3 normal;
          const SimTK::Vec3 nearest = other.findNearestPoint(X_oG * p_G, inside, normal);
          if (inside) depth = std::max(depth, (X_Go * nearest - p_G).norm());
        }
      };
      accumulate(g1, tc.getSurface1Faces(), X_G1, g2, X_G2, 1.0);
      accumulate(g2, tc.getSurface2Faces(), X_G2, g1, X_G1, -1.0);
      if (n12.isZero() && sum.norm() > 0.0) n12 = sum.normalized();
    }
    if (n12.isZero()) n12 = from_vec3(cf.getForceOnSurface2()[1]).normalized();
    if (!n12.allFinite()) continue;
    sim::Contact out;
    out.a = std::min(h1, h2);
    out.b = std::max(h1, h2);
    out.position = from_vec3(cf.getContactPoint());
    out.normal = out.b == h2 ? n12 : Eigen::Vector3d(-n12);
    out.depth = depth;
    out.normal_force = std::max(0.0, from_vec3(cf.getForceOnSurface2()[1]).dot(n12));
    contacts_.push_back(out);
  }
  contacts_valid_ = true;
  return contacts_;
}

}  // namespace

SimbodyStatistics simbody_statistics(const sim::PhysicsBackend& backend) {
  const auto* b = dynamic_cast<const SimbodyBackend*>(&backend);
  if (!b)
    throw InputError("simbody_statistics: backend '" + backend.name() +
                     "' is not the Simbody backend");
  return b->statistics();
}

std::unique_ptr<sim::PhysicsBackend> make_simbody_backend(const sim::BackendSetup& setup,
                                                          const SimbodyOptions& options) {
  return std::make_unique<SimbodyBackend>(setup, options);
}

}  // namespace nbvgrasp::backends
