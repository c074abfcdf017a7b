#pragma once

// Oracle grasps: antipodal parallel-jaw grasps on a scene's target computed from the ground truth
// (the catalog collision meshes in the scene's poses), so that engine comparisons and per-scene
// graspability do not depend on what a detector finds in a reconstruction (docs/ENGINES.md).

#include <cstdint>
#include <string>
#include <vector>

#include "nbvgrasp/grasp/grasp.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp {
class ObjectCatalog;
}

namespace nbvgrasp::sim {

/// Parameters of sample_oracle_grasps. The defaults suit the Franka Hand and mu = 1.
struct OracleGraspOptions {
  /// Area-weighted random points on the target's surface; each is a candidate first contact.
  int surface_samples = 300;
  /// Both contact normals within this angle (deg) of the closing line: a friction cone of
  /// mu = tan(20 deg) = 0.36, well inside physics.friction = 1, so that the grasp does not rely on
  /// the engine's friction model at its limit.
  double cone_deg = 20.0;
  /// Widths accepted between the contacts (m): at least min_width, and at most the hand's maximum
  /// opening less min_clearance on each side. The hand is checked open to
  /// min(max width, width + 2 opening_margin), as GraspExecutor opens it.
  double min_width = 0.004;
  double min_clearance = 0.004;
  double opening_margin = 0.01;
  /// TCP offsets (m) back along the approach tried per grasp: the contacts may lie anywhere on the
  /// 18.5 mm pads, and a raised TCP keeps the finger tips off the table for flat objects.
  std::vector<double> tcp_offsets{0.0, 0.004, 0.007};
  /// Approach directions tried per closing line, evenly spaced about it; those tilted more than
  /// max_tilt_deg from straight down are skipped (the arm reaches a cluttered table from above).
  int approaches = 12;
  double max_tilt_deg = 60.0;
  /// Collision check of the open hand against every object's collision-mesh vertices and face
  /// centroids and the table, at the grasp and back along the approach up to this distance (m).
  double approach_distance = 0.05;
  double table_clearance = 0.002;  ///< m between the table and any hand part
  /// Grasps whose centres are closer than this (m) and whose closing axes are within 20 deg of
  /// each other count as one (the better one is kept).
  double min_spacing = 0.01;
  int max_grasps = 10;     ///< best grasps returned (< 0: all)
  std::uint64_t seed = 0;  ///< surface sampling stream (make_rng(seed, "oracle-grasps"))
};

/// Antipodal grasps on `scene.objects[target]` (the scene's target when target < 0), best first.
/// Each: a surface point p with outward normal n, the line from p along -n leaving the target at q
/// (first exit of the ray), both normals within the cone of that line, width |q - p| within
/// [min_width, hand.max_width - 2 min_clearance], TCP at (p + q) / 2 (or moved back along the
/// approach by one of tcp_offsets), approach
/// perpendicular to the line, and the hand model (fingers open to width + 2 opening_margin) free of
/// every object and the table along the approach. Quality in [0, 1]: the mean of the two normals'
/// alignment with the line (cosines) and of the approach's alignment with straight down, mapped so
/// that a perfectly antipodal top-down grasp scores 1. Deterministic for a given seed. Throws
/// InputError when there is no such target.
std::vector<grasp::Grasp> sample_oracle_grasps(const Scene& scene, const ObjectCatalog& catalog,
                                               int target = -1,
                                               const OracleGraspOptions& options = {},
                                               const grasp::HandModel& hand = {});

}  // namespace nbvgrasp::sim
