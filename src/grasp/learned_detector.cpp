#include <algorithm>

#include "candidate_sampler.hpp"
#include "grasp_nms.hpp"
#include "learned_features.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/grasp/grasp_quality_model.hpp"
#include "nbvgrasp/grasp/learned_detector.hpp"

namespace nbvgrasp::grasp {

namespace {

// q of each candidate from the model's feature columns (their indices in grasp_feature_names()).
std::vector<double> predict_columns(const GraspQualityModel& model,
                                    const std::vector<GraspCandidate>& candidates,
                                    const std::vector<std::size_t>& columns) {
  std::vector<float> rows;
  rows.reserve(candidates.size() * columns.size());
  if (columns.size() == kGraspFeatureCount) {  // the model's features are this build's
    for (const GraspCandidate& c : candidates)
      rows.insert(rows.end(), c.features.begin(), c.features.end());
  } else {
    for (const GraspCandidate& c : candidates)
      for (std::size_t k : columns) rows.push_back(c.features[k]);
  }
  std::vector<double> q = model.predict_batch(rows.data(), candidates.size());
  for (double& v : q) v = std::clamp(v, 0.0, 1.0);
  return q;
}

}  // namespace

std::vector<double> predict_candidate_quality(const GraspQualityModel& model,
                                              const std::vector<GraspCandidate>& candidates) {
  return predict_columns(model, candidates,
                         model_feature_columns(model, grasp_feature_names(), "learned detector"));
}

std::vector<Grasp> LearnedDetector::detect(const perception::TsdfVolume& tsdf) {
  return detect_near(tsdf, nullptr);
}

std::vector<Grasp> LearnedDetector::detect_in(const perception::TsdfVolume& tsdf,
                                              const Aabb& region) {
  if (region.empty()) {
    diagnostics_.clear();
    return {};
  }
  return keep_in_region(detect_near(tsdf, &region), region);
}

std::vector<Grasp> LearnedDetector::detect_near(const perception::TsdfVolume& tsdf,
                                                const Aabb* region) {
  if (!model_)
    throw InputError(
        "learned detector: no quality model loaded (grasp.quality_model; train one "
        "with `nbvgrasp grasp-model train`)");
  // One field and lattice set for the candidates and the descent check; only the feature groups
  // the model reads (a model of an older build skips the newer, costlier ones).
  const detail::FeatureEvaluator ev(options_, tsdf, detail::feature_groups_of(model_columns_));
  std::vector<GraspCandidate> cands = candidates_on(ev, tsdf, false, region);
  const std::vector<double> q = predict_columns(*model_, cands, model_columns_);
  std::vector<Grasp> scored;
  scored.reserve(cands.size());
  for (std::size_t i = 0; i < cands.size(); ++i) {
    scored.push_back(cands[i].grasp);
    scored.back().quality = q[i];
  }
  sort_by_quality(&scored);
  std::size_t descent = 0;
  const double h = tsdf.grid().voxel_size();
  std::vector<Grasp> out = detail::suppress_non_maxima(
      scored, options_.sampler.nms_radius_voxels * h, [&](const Grasp& g) {
        if (!options_.check_descent || ev.descent_clear(g)) return true;
        ++descent;
        return false;
      });
  if (descent > 0) diagnostics_.emplace_back(to_string(CertainRejection::kDescent), descent);
  return out;
}

}  // namespace nbvgrasp::grasp
