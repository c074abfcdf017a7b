#pragma once

// Internal to the grasp module: candidate closing lines from the observed surface of the map.

#include <vector>

#include <Eigen/Core>

#include "map_field.hpp"
#include "nbvgrasp/grasp/antipodal_detector.hpp"

namespace nbvgrasp::grasp::detail {

struct Candidate {
  Eigen::Vector3d point;     // on the closing line, expected inside material
  Eigen::Vector3d approach;  // unit
  Eigen::Vector3d closing;   // unit, orthogonal to approach
};

struct SurfacePoint {
  Eigen::Vector3d p;
  Eigen::Vector3d n;
};

// Zero crossings of the field along grid lines between observed neighbouring centres, at most one
// per block of b^3 voxels (the first in C order), with the normalised gradient as the outward
// normal.
std::vector<SurfacePoint> surface_points(const MapField& f, int b, double min_z);

// Extra approaches to surface points facing up: `count` azimuths at `angle_deg` from vertical.
struct TiltedApproaches {
  int count = 0;
  double angle_deg = 0.0;
};

// Every closing line of every surface point (docs/GRASPING.md, "Candidates"), in a fixed order.
std::vector<Candidate> generate_candidates(const AntipodalOptions& o,
                                           const std::vector<SurfacePoint>& points, double h,
                                           const TiltedApproaches& tilted = {});

// Canonical closing direction: the fingers are symmetric, so y and -y describe the same grasp; keep
// the one whose first non-negligible component (world x, then y, then z) is positive.
Eigen::Vector3d canonical_closing(const Eigen::Vector3d& y);

}  // namespace nbvgrasp::grasp::detail
