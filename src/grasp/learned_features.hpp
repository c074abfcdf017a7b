#pragma once

// Internal to the grasp module: the learned detector's features of one closing line.

#include <vector>

#include <Eigen/Core>

#include "antipodal_evaluator.hpp"
#include "nbvgrasp/grasp/learned_detector.hpp"

namespace nbvgrasp::grasp::detail {

/// Computes GraspCandidate features over one map. The analytic Evaluator supplies the field, the
/// chord search and (for comparison) the analytic verdict of the same line.
class FeatureEvaluator {
 public:
  FeatureEvaluator(const LearnedDetectorOptions& options, const perception::TsdfVolume& tsdf);

  const Evaluator& analytic() const { return analytic_; }

  /// Features of the closing line; returns the certain rejection (kNone: *out is filled).
  /// `with_analytic`: also the analytic detector's verdict (costly: its hand check at full
  /// resolution; only grasp data and diagnostics need it).
  CertainRejection evaluate(const Candidate& cand, GraspCandidate* out, bool with_analytic) const;

  /// The descent check on an accepted grasp: the open hand at the pregrasp swept up to the transit
  /// height must stay `approach_margin` away from observed occupied space.
  bool descent_clear(const Grasp& g) const;

 private:
  struct Counts {
    int total = 0, unknown = 0, occupied = 0;
  };
  Counts count_states(const std::vector<Eigen::Vector3d>& lattice, const Eigen::Vector3d& c,
                      const Eigen::Matrix3d& R) const;

  const LearnedDetectorOptions& o_;
  Evaluator analytic_;
  double h_;
  std::vector<Eigen::Vector3d> palm_, camera_, approach_fingers_;
  std::vector<std::vector<Eigen::Vector3d>> descent_;  ///< palm, camera, fingers at full opening
  std::vector<std::pair<double, double>> normal_offsets_;  ///< contact-normal samples on the pad
};

}  // namespace nbvgrasp::grasp::detail
