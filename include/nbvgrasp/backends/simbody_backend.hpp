#pragma once

#include <cstddef>
#include <memory>

#include "nbvgrasp/core/triangle_mesh.hpp"
#include "nbvgrasp/physics/physics_backend.hpp"

namespace nbvgrasp::backends {

/// Engine parameters of the Simbody backend that sim::PhysicsConfig does not cover. The defaults
/// are the measured settings of docs/ENGINES.md; physics.friction and physics.table_friction still
/// give the pair friction coefficients, physics.time_step the granularity of step().
struct SimbodyOptions {
  /// CPodes (BDF, Newton) relative accuracy; 1e-3 holds a grasp, 1e-2 blew up in the reference
  /// runs.
  double accuracy = 1e-3;
  /// Largest internal step (s): bounds how far a falling object moves between contact checks.
  double max_step = 0.005;
  /// Elastic-foundation stiffness per unit area and penetration (N/m^3): pressure = stiffness *
  /// depth.
  double stiffness = 1e8;
  /// Hunt-Crossley dissipation (s/m): normal force = elastic force * (1 + dissipation * depth
  /// rate). The damping force is proportional to the elastic force, so light contacts are nearly
  /// elastic (restitution about 1 - 2/3 c v at impact speed v): at 2 s/m a scanned YCB can, resting
  /// on a few face centroids of its bumpy bottom, kept rocking and hopping for seconds at cm/s
  /// (docs/ENGINES.md). 50 s/m makes impacts above 2 cm/s inelastic, as ODE's contacts are.
  double dissipation = 50.0;
  /// Friction transition velocity (m/s): below it friction grows from 0 (Simbody has no true
  /// stiction), so a held object creeps at a fraction of this speed.
  double transition_velocity = 1e-3;
  /// Elastic layer thickness (m) stored on every contact surface (Simbody requires > 0 for meshes).
  double thickness = 1e-3;
  /// Contact meshes are refined (red-green midpoint splits) until no edge is longer than this (m):
  /// elastic-foundation springs sit at face centroids, so a box face of two triangles would rest on
  /// two points only.
  double object_max_edge = 0.02;
  /// Finger pads keep their 12-face box: mesh-mesh cost grows with the faces in contact, and the
  /// object's faces inside the pad give the spring distribution.
  double pad_max_edge = 1.0;
  /// Mesh-mesh contacts use a tracker that visits only the contact region (docs/ENGINES.md); false
  /// restores Simbody's own, which classifies every face of both meshes on every evaluation.
  bool local_mesh_tracker = true;
  /// Half-space-mesh contacts use a tracker on flat vertex arrays with a bounding-sphere early-out;
  /// false restores Simbody's OBB-tree descent (same faces, slower).
  bool flat_half_space_tracker = true;
  /// The mesh-mesh tracker descends its own flat box trees (built once per mesh) instead of
  /// Simbody's OBB trees; same faces, faster. Only with local_mesh_tracker.
  bool flat_mesh_trees = true;
  /// Mesh contacts use nbvgrasp's elastic-foundation force with friction mu v / sqrt(v^2 + v_t^2)
  /// (docs/ENGINES.md); false restores Simbody's ElasticFoundation generator and its Stribeck
  /// curve.
  bool linear_friction = true;
  /// Refinement stops before a mesh exceeds this many faces.
  std::size_t max_faces = 12000;
};

/// Builds the Simbody implementation of sim::PhysicsBackend (docs/ENGINES.md lists its model).
/// Prefer sim::make_backend("simbody", setup), which validates the setup first.
std::unique_ptr<sim::PhysicsBackend> make_simbody_backend(
    const sim::BackendSetup& setup, const SimbodyOptions& options = SimbodyOptions());

/// Integrator counters of a Simbody backend since it was built (for profiling and
/// docs/PERFORMANCE.md).
struct SimbodyStatistics {
  long steps_taken = 0;
  long steps_attempted = 0;
  long realizations = 0;  ///< force evaluations, each with full contact tracking
  long error_test_failures = 0;
  long convergence_failures = 0;
  long newton_iterations = 0;
};

/// Counters of `backend`, which must be a Simbody backend (InputError otherwise).
SimbodyStatistics simbody_statistics(const sim::PhysicsBackend& backend);

/// Splits edges longer than `max_edge` at their midpoints (shared by both faces, so a closed,
/// consistently oriented 2-manifold stays one) until no edge is longer or the next pass would
/// exceed `max_faces`. The surface itself is unchanged.
TriangleMesh refine_mesh(const TriangleMesh& mesh, double max_edge, std::size_t max_faces);

/// Closed box mesh of full sides `size` centred at `center`, outward faces.
TriangleMesh box_mesh(const Eigen::Vector3d& size,
                      const Eigen::Vector3d& center = Eigen::Vector3d::Zero());

/// Closed capsule mesh along +z from the origin to (0, 0, length) (a sphere when length is 0).
TriangleMesh capsule_mesh(double radius, double length, int slices = 12, int rings = 4);

}  // namespace nbvgrasp::backends
