#pragma once

// Internal to the grasp module: the learned detector's features of one closing line.

#include <vector>

#include <Eigen/Core>

#include "antipodal_evaluator.hpp"
#include "hand_lattice.hpp"
#include "nbvgrasp/grasp/learned_detector.hpp"

namespace nbvgrasp::grasp::detail {

/// Groups of features that cost enough to be computed only for a model that reads them (the
/// grasp-data generator computes all). Which feature is in which group follows its name.
enum FeatureGroup : unsigned {
  kCoreFeatures = 1u,
  kMassFeatures = 2u,        ///< mass_5cm .. rise_10cm
  kBodyGapFeatures = 4u,     ///< palm_gap_occupied, palm_gap_nonfree
  kBodyShellFeatures = 8u,   ///< body_shell_occupied, body_shell_unknown
  kFingerGapFeatures = 16u,  ///< finger_gap_occupied, finger_gap_nonfree
  kAllFeatures = 31u,
};
/// The group of feature `index` (grasp_feature_names() order).
unsigned feature_group(int index);
/// The groups a model reading these feature columns needs.
unsigned feature_groups_of(const std::vector<std::size_t>& columns);

/// Computes GraspCandidate features over one map. The analytic Evaluator supplies the field, the
/// chord search and (for comparison) the analytic verdict of the same line.
class FeatureEvaluator {
 public:
  /// `groups`: the feature groups to compute; the others are NaN in every candidate.
  FeatureEvaluator(const LearnedDetectorOptions& options, const perception::TsdfVolume& tsdf,
                   unsigned groups = kAllFeatures);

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
    void add(const Counts& k) {
      total += k.total;
      unknown += k.unknown;
      occupied += k.occupied;
    }
  };
  /// Voxel states of the lattice points c + R * o. `stop_at_occupied`: return at the first
  /// occupied point (the counts are then incomplete; only occupied > 0 is meaningful).
  Counts count_states(const LatticeBox& lattice, const Eigen::Vector3d& c, const Eigen::Matrix3d& R,
                      bool stop_at_occupied) const;
  /// Whether the column (i, j) holds an observed occupied voxel in z indices [k0, k1].
  bool column_occupied(int i, int j, int k0, int k1) const {
    const std::size_t base = (static_cast<std::size_t>(i) * n_ + j) * (n_ + 1);
    return occupied_below_[base + k1 + 1] != occupied_below_[base + k0];
  }

  /// Per column o (grasp frame), the nearest t in [0, reach] (steps of half a voxel) at which
  /// c + R (o + t e) is occupied, and not free, e = sign * the grasp-frame `axis` (for the closing
  /// axis, y, also times the sign of o.y: inward for both fingers); lowers *occupied and *nonfree
  /// to the least over the columns.
  void first_along(const std::vector<Eigen::Vector3d>& columns, int axis, double sign, double reach,
                   const Eigen::Vector3d& c, const Eigen::Matrix3d& R, double* occupied,
                   double* nonfree) const;

  /// Sum of a summed-volume table over the index box [lo, hi] (inclusive, inside the grid).
  int box_sum(const std::vector<int>& table, const int* lo, const int* hi) const;
  /// What is not free (material or hidden) among the voxels centred within `half` of c (a
  /// world-aligned cube): its volume (m^3) and centroid (undefined when the volume is 0).
  struct Mass {
    double volume = 0.0;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  };
  Mass mass_near(const Eigen::Vector3d& c, double half) const;
  /// Whether every voxel of the index box [lo, hi] (inclusive, inside the grid) is free.
  bool box_free(const int* lo, const int* hi) const;
  /// Whether every point with grid coordinates in [glo, ghi] is free (or outside the grid).
  bool voxels_free(const double* glo, const double* ghi) const;

  const LearnedDetectorOptions& o_;
  unsigned groups_;
  Evaluator analytic_;
  double h_;
  int n_;
  LatticeBox palm_, camera_;
  std::vector<LatticeBox> approach_fingers_;
  std::vector<std::vector<Eigen::Vector3d>> descent_;  ///< palm, camera, fingers at full opening
  std::vector<std::pair<double, double>> normal_offsets_;  ///< contact-normal samples on the pad
  /// Starting points of the gap features (grasp frame): the palm's and camera's faces, and the
  /// open fingers' inner faces over the approach.
  std::vector<Eigen::Vector3d> gap_columns_body_, gap_columns_fingers_;
  /// One-layer lattices of the shell around the body's sweep (its sides and front).
  std::vector<LatticeBox> body_shell_;
  /// Per column (i, j): the number of occupied voxels below z index k, k = 0 .. n.
  std::vector<int> occupied_below_;
  /// Summed-volume table of the voxels that are not free: entry (i, j, k) counts those with all
  /// indices below (i, j, k), i, j, k = 0 .. n.
  std::vector<int> nonfree_sums_;
  /// The same tables of the voxels' i, j, k indices (first moments of the voxels not free).
  std::vector<int> mass_i_sums_, mass_j_sums_, mass_k_sums_;
};

}  // namespace nbvgrasp::grasp::detail
