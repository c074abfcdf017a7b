#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/grasp/grasp.hpp"
#include "nbvgrasp/grasp/grasp_detector.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"

namespace nbvgrasp::grasp {

/// Parameters of the analytic detector; docs/GRASPING.md explains each stage. Defaults are the ones
/// the trials use (`antipodal` built from GraspConfig takes all of them except the friction
/// coefficient).
struct AntipodalOptions {
  HandModel hand;
  double friction_coefficient =
      0.5;  ///< mu of the friction cone (GraspConfig::friction_coefficient)

  // Candidate generation.
  int surface_block = 2;  ///< one surface point per block of surface_block^3 voxels
  double min_surface_height =
      0.01;  ///< surface points below this height above the table are skipped (m)
  bool approach_against_normal = true;
  bool approach_top_down = true;
  int yaw_count = 6;  ///< closing directions per approach when the approach faces the surface
  std::vector<double> depths{0.01, 0.02,
                             0.03};  ///< TCP pushed this far below the surface point (m)
  std::vector<double> tangent_yaw_offsets_deg{0.0, -20.0,
                                              20.0};  ///< around the normal-aligned closing
  /// Also try each scored chord moved to the widest nearby chord of a curved surface
  /// (docs/GRASPING.md).
  bool refine_chords = true;
  double max_approach_up = 0.0;  ///< approaches with a world z component above this are skipped

  // Checks.
  double table_height = 0.0;       ///< world z of the table top; everything below is occupied
  double table_clearance = 0.003;  ///< hand parts must stay this far above the table (m)
  double min_width = 0.005;        ///< contacts closer than this are rejected (m)
  double width_margin = 0.005;     ///< contacts must be closer than max_width - width_margin (m)
  double approach_sweep =
      0.05;  ///< the open hand is checked along -approach this far (pregrasp, m)
  double contact_tolerance =
      0.004;  ///< hand-surface tolerance at the contacts, for sweeps and support (m)
  double sample_spacing_voxels =
      1.0;  ///< collision samples per voxel along each box edge (spacing)

  // Quality q = q_a^w_a * q_s^w_s * q_w^w_w * q_o^w_o (weights sum to 1).
  double weight_antipodal = 0.4;
  double weight_support = 0.3;
  double weight_width = 0.15;
  double weight_observed = 0.15;
  double width_ramp = 0.01;  ///< q_w falls linearly to 0 over this much below the width limit (m)

  double nms_radius_voxels =
      2.0;  ///< grasps whose positions are this close to a better one are dropped

  /// Throws ConfigError naming the field for a value out of range.
  void validate() const;
};

/// Why a candidate was rejected (kNone: accepted).
enum class GraspRejection {
  kNone,
  kNoContact,  ///< the closing line does not start inside material or a finger meets nothing
  kWidth,      ///< contact distance outside (min_width, max_width - width_margin)
  kFriction,   ///< a contact normal lies outside the friction cone
  kGap,        ///< free space between the contacts (two objects or a concavity between the fingers)
  kUnobserved,  ///< a hand part (or the closing path) enters unobserved space
  kCollision,   ///< a hand part (at the grasp, while closing, or on the approach) enters occupied
                ///< space
  kTable,       ///< a hand part comes closer to the table than table_clearance
};
std::string to_string(GraspRejection rejection);

/// The four factors of the quality (docs/GRASPING.md).
struct QualityTerms {
  double antipodal =
      0.0;  ///< friction-cone alignment of both contact normals with the closing line
  double support =
      0.0;  ///< fraction of pad samples with surface under them (geometric mean of both pads)
  double width = 0.0;     ///< margin to the width limits
  double observed = 0.0;  ///< observed fraction of the closing region between the pads
};

/// Result of evaluating one candidate pose.
struct GraspEvaluation {
  GraspRejection rejection = GraspRejection::kNoContact;
  Grasp grasp;  ///< re-centred between the contacts; valid when rejection == kNone
  QualityTerms terms;
  std::array<Eigen::Vector3d, 2> contacts{};  ///< -y finger, +y finger (world)
  std::array<Eigen::Vector3d, 2> normals{};   ///< outward unit normals at the contacts (world)

  bool accepted() const { return rejection == GraspRejection::kNone; }
};

/// Analytic antipodal detector (registered as `antipodal`): candidates from observed TSDF surface
/// points, contacts found by closing the fingers along the closing line, Franka Hand collision
/// checks against observed free space, antipodal quality, non-maximum suppression. See
/// docs/GRASPING.md.
class AntipodalDetector : public GraspDetector {
 public:
  /// Throws ConfigError for invalid options.
  explicit AntipodalDetector(const AntipodalOptions& options = {});
  /// Defaults with config.friction_coefficient.
  explicit AntipodalDetector(const GraspConfig& config);

  const AntipodalOptions& options() const { return options_; }

  std::vector<Grasp> detect(const perception::TsdfVolume& tsdf) override;
  std::string name() const override { return "antipodal"; }

  /// Runs every stage of the detector on one candidate: T_world_grasp gives the approach (z), the
  /// closing direction (y) and a point of the closing line (the origin), which must lie inside
  /// material; the result is re-centred between the contacts found along that line and, when it
  /// passes, moved onto the widest chord under the pads as detect() does (docs/GRASPING.md, step
  /// 7). Used by tests and diagnostics.
  GraspEvaluation evaluate(const perception::TsdfVolume& tsdf, const Pose& T_world_grasp) const;

  /// Statistics of the last detect() call.
  struct Stats {
    std::size_t surface_points = 0;
    std::size_t candidates = 0;  ///< closing lines tried
    std::size_t scored = 0;      ///< candidates that passed contact, width and friction checks
    std::size_t collision_checked = 0;
    std::size_t accepted = 0;  ///< grasps returned
    /// Candidates per outcome of their last stage, indexed by GraspRejection (kNone: accepted or
    /// suppressed).
    std::array<std::size_t, 8> outcomes{};
  };
  const Stats& last_stats() const { return stats_; }
  /// Closing lines of the last detect() rejected per reason (GraspRejection names), nonzero ones.
  std::vector<std::pair<std::string, std::size_t>> diagnostics() const override;

 private:
  AntipodalOptions options_;
  Stats stats_;
};

}  // namespace nbvgrasp::grasp
