#pragma once

#include <array>
#include <string>
#include <vector>

#include "nbvgrasp/grasp/antipodal_detector.hpp"
#include "nbvgrasp/grasp/grasp.hpp"

namespace nbvgrasp::grasp {

/// Number of entries of a grasp's feature vector (the learned quality's input).
inline constexpr int kGraspFeatureCount = 39;

/// Names of the features, in vector order (docs/GRASPING.md, "Learned grasp quality", explains
/// each). A model stores them and refuses a detector whose list differs.
const std::vector<std::string>& grasp_feature_names();

/// One candidate of the learned detector before its quality is known: the grasp (quality 0), its
/// features and, for comparison, what the analytic detector says of the same closing line.
struct GraspCandidate {
  Grasp grasp;
  std::array<float, kGraspFeatureCount> features{};
  /// The analytic detector's quality of the same closing line; 0 where it rejects it.
  double analytic_quality = 0.0;
  GraspRejection analytic_rejection = GraspRejection::kNone;
};

}  // namespace nbvgrasp::grasp
