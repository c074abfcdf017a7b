#include <utility>

#include "candidate_sampler.hpp"
#include "learned_features.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/grasp/grasp_quality_model.hpp"
#include "nbvgrasp/grasp/learned_detector.hpp"

namespace nbvgrasp::grasp {

LearnedDetector::LearnedDetector(const LearnedDetectorOptions& options) : options_(options) {
  options_.validate();
}

LearnedDetector::LearnedDetector(const LearnedDetectorOptions& options,
                                 std::shared_ptr<const GraspQualityModel> model)
    : options_(options), model_(std::move(model)) {
  options_.validate();
  // A model trained on a subset of this build's features (an older build's) works: its columns
  // are looked up by name once here, not per tick.
  if (model_)
    model_columns_ = model_feature_columns(*model_, grasp_feature_names(), "learned detector");
}

LearnedDetector::~LearnedDetector() = default;

std::vector<std::pair<std::string, std::size_t>> LearnedDetector::diagnostics() const {
  return diagnostics_;
}

std::vector<GraspCandidate> LearnedDetector::candidates(const perception::TsdfVolume& tsdf,
                                                        bool with_analytic) {
  return candidates_on(detail::FeatureEvaluator(options_, tsdf), tsdf, with_analytic);
}

std::vector<GraspCandidate> LearnedDetector::candidates_on(const detail::FeatureEvaluator& ev,
                                                           const perception::TsdfVolume& tsdf,
                                                           bool with_analytic, const Aabb* region) {
  const AntipodalOptions& s = options_.sampler;
  const double h = tsdf.grid().voxel_size();
  const auto points = detail::surface_points(ev.analytic().field(), s.surface_block,
                                             s.table_height + s.min_surface_height);
  // Re-centring moves a grasp along its closing line by less than half the hand's opening, so a
  // line starting further than that from the near region cannot end in it.
  Aabb near, reach;
  if (region) {
    near = region->grown(s.nms_radius_voxels * h);
    reach = near.grown(0.5 * s.hand.max_width);
  }
  std::size_t counts[6] = {};
  std::vector<GraspCandidate> out;
  const detail::TiltedApproaches tilted{options_.tilted_approaches, options_.tilted_approach_deg};
  for (detail::Candidate cand : detail::generate_candidates(s, points, h, tilted)) {
    if (region && !reach.contains(cand.point)) continue;
    cand.closing = detail::canonical_closing(cand.closing);
    GraspCandidate c;
    const CertainRejection r = ev.evaluate(cand, &c, with_analytic);
    if (r == CertainRejection::kNone && region && !near.contains(c.grasp.position())) continue;
    ++counts[static_cast<int>(r)];
    if (r == CertainRejection::kNone) out.push_back(c);
  }
  diagnostics_.clear();
  for (int r = 1; r < 6; ++r)
    if (counts[r] > 0)
      diagnostics_.emplace_back(to_string(static_cast<CertainRejection>(r)), counts[r]);
  return out;
}

GraspCandidate evaluate_learned_candidate(const perception::TsdfVolume& tsdf,
                                          const Pose& T_world_grasp,
                                          const LearnedDetectorOptions& options,
                                          CertainRejection* rejection) {
  if (!is_valid_pose(T_world_grasp, 1e-6))
    throw InputError("learned detector: T_world_grasp is not a rigid transform");
  options.validate();
  const detail::FeatureEvaluator ev(options, tsdf);
  GraspCandidate c;
  const detail::Candidate cand{T_world_grasp.translation(), T_world_grasp.linear().col(2),
                               T_world_grasp.linear().col(1)};
  CertainRejection r = ev.evaluate(cand, &c, true);
  if (r == CertainRejection::kNone && options.check_descent && !ev.descent_clear(c.grasp))
    r = CertainRejection::kDescent;
  if (rejection) *rejection = r;
  return c;
}

}  // namespace nbvgrasp::grasp
