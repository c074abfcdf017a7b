#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/grasp/antipodal_detector.hpp"
#include "nbvgrasp/grasp/grasp_detector.hpp"
#include "nbvgrasp/grasp/grasp_features.hpp"

namespace nbvgrasp::grasp {

class GraspQualityModel;
namespace detail {
class FeatureEvaluator;
}

/// Options of the learned detector beyond the candidate sampler's (AntipodalOptions).
struct LearnedDetectorOptions {
  AntipodalOptions sampler;  ///< candidate generation and hand geometry; its quality weights unused
  /// Lattice spacing (voxels) of the hand parts whose unobserved / occupied fractions are features.
  double feature_spacing_voxels = 2.0;
  /// The executor's descent: the open hand at the pregrasp is swept straight up to this height
  /// (m above the table; GraspExecutorOptions::transit_height) and must not enter observed
  /// occupied space closer than `approach_margin`.
  double descent_height = 0.25;
  double approach_margin = 0.01;
  bool check_descent = true;
  /// Approaches to surfaces facing up (normal within 30 deg of +z) from `tilted_approaches`
  /// azimuths at `tilted_approach_deg` from vertical, besides top-down and against the normal
  /// (GraspConfig::tilted_approaches; docs/GRASPING.md, "Candidates").
  int tilted_approaches = 4;
  double tilted_approach_deg = 30.0;
  void validate() const;
};

/// The options the `learned` detector of `config` runs with (friction, tilted approaches; the
/// rest at their defaults): the registered factory and the grasp-data generator use the same.
LearnedDetectorOptions learned_detector_options(const GraspConfig& config);

/// Why a learned-detector candidate was dropped: only rejections that are certain from the map.
enum class CertainRejection {
  kNone,
  kNoMaterial,  ///< the closing line does not start inside (observed or hidden) material
  kWidth,       ///< the chord is narrower than min_width or wider than the hand opens
  kTable,       ///< a hand part would be below the table top
  kOccupied,    ///< the palm, camera or an open finger lies in observed occupied space
  kDescent,     ///< the straight descent from the transit height passes observed occupied space
};
std::string to_string(CertainRejection rejection);

/// Grasp detector with a learned success probability (registered as `learned`): the analytic
/// detector's candidate closing lines, only certain rejections, features of each (the soft terms
/// the analytic detector thresholds, unobserved space around the hand, table distance, geometry),
/// q = P(success | features) from a GraspQualityModel trained on physics-labelled grasps
/// (`nbvgrasp grasp-data generate`, `nbvgrasp grasp-model train`), non-maximum suppression in q
/// order and the descent check on the survivors. docs/GRASPING.md.
class LearnedDetector : public GraspDetector {
 public:
  /// Without a model: candidates() works, detect() throws.
  explicit LearnedDetector(const LearnedDetectorOptions& options = {});
  /// Throws InputError when the model was trained on other features than grasp_feature_names().
  LearnedDetector(const LearnedDetectorOptions& options,
                  std::shared_ptr<const GraspQualityModel> model);
  ~LearnedDetector() override;

  /// Every candidate that passes the certain rejections, with features and the analytic verdict,
  /// in generation order (the grasp-data generator labels these). No descent check.
  /// `with_analytic`: fill analytic_quality / analytic_rejection (the grasp-data generator's
  /// baseline; several times the cost of the features).
  std::vector<GraspCandidate> candidates(const perception::TsdfVolume& tsdf,
                                         bool with_analytic = true);

  std::vector<Grasp> detect(const perception::TsdfVolume& tsdf) override;
  /// Only the candidates that can end within one suppression radius of `region` are evaluated and
  /// scored (the loop's cost per tick: docs/PERFORMANCE.md); nothing for an empty region.
  std::vector<Grasp> detect_in(const perception::TsdfVolume& tsdf, const Aabb& region) override;
  std::string name() const override { return "learned"; }
  std::vector<std::pair<std::string, std::size_t>> diagnostics() const override;

  const LearnedDetectorOptions& options() const { return options_; }

 private:
  /// `region`: only candidates whose grasp position ends within one suppression radius of it
  /// (all when null).
  std::vector<GraspCandidate> candidates_on(const detail::FeatureEvaluator& ev,
                                            const perception::TsdfVolume& tsdf, bool with_analytic,
                                            const Aabb* region = nullptr);
  std::vector<Grasp> detect_near(const perception::TsdfVolume& tsdf, const Aabb* region);

  LearnedDetectorOptions options_;
  std::shared_ptr<const GraspQualityModel> model_;
  /// Where the model's features sit in grasp_feature_names().
  std::vector<std::size_t> model_columns_;
  std::vector<std::pair<std::string, std::size_t>> diagnostics_;
};

/// q of each candidate as the learned detector scores it: one batch prediction of `model` over the
/// candidates' features, clamped to [0, 1].
std::vector<double> predict_candidate_quality(const GraspQualityModel& model,
                                              const std::vector<GraspCandidate>& candidates);

/// Features of one grasp pose on a map, as the learned detector computes them (T_world_grasp's
/// origin on the closing line inside material). `rejection` says why it would be dropped.
GraspCandidate evaluate_learned_candidate(const perception::TsdfVolume& tsdf,
                                          const Pose& T_world_grasp,
                                          const LearnedDetectorOptions& options,
                                          CertainRejection* rejection);

}  // namespace nbvgrasp::grasp
