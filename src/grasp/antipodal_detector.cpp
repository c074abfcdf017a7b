#include "nbvgrasp/grasp/antipodal_detector.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>

#include "antipodal_evaluator.hpp"
#include "candidate_sampler.hpp"
#include "grasp_nms.hpp"
#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::grasp {

std::string to_string(GraspRejection rejection) {
  switch (rejection) {
    case GraspRejection::kNone:
      return "accepted";
    case GraspRejection::kNoContact:
      return "no-contact";
    case GraspRejection::kWidth:
      return "width";
    case GraspRejection::kFriction:
      return "friction";
    case GraspRejection::kGap:
      return "gap";
    case GraspRejection::kUnobserved:
      return "unobserved";
    case GraspRejection::kCollision:
      return "collision";
    case GraspRejection::kTable:
      return "table";
  }
  return "unknown";
}

std::vector<std::pair<std::string, std::size_t>> AntipodalDetector::diagnostics() const {
  std::vector<std::pair<std::string, std::size_t>> out;
  for (std::size_t k = 1; k < stats_.outcomes.size(); ++k)
    if (stats_.outcomes[k] > 0)
      out.emplace_back(to_string(static_cast<GraspRejection>(k)), stats_.outcomes[k]);
  return out;
}

void AntipodalOptions::validate() const {
  auto fail = [](const std::string& field, double value, const std::string& expected) {
    throw ConfigError("antipodal detector: " + field + " = " + std::to_string(value) +
                      ", expected " + expected);
  };
  auto finite = [](double v) { return std::isfinite(v); };
  if (!(finite(friction_coefficient) && friction_coefficient > 0.0))
    fail("friction_coefficient (grasp.friction_coefficient)", friction_coefficient, "> 0");
  if (!(hand.max_width > 0.0 && finite(hand.max_width)))
    fail("hand.max_width", hand.max_width, "> 0");
  if (!(hand.finger_tip_z > hand.finger_base_z))
    fail("hand.finger_tip_z", hand.finger_tip_z, "> finger_base_z");
  if (surface_block < 1) fail("surface_block", surface_block, ">= 1");
  if (yaw_count < 1) fail("yaw_count", yaw_count, ">= 1");
  if (!approach_against_normal && !approach_top_down)
    throw ConfigError(
        "antipodal detector: at least one of approach_against_normal, approach_top_down is needed");
  for (double d : depths)
    if (!(finite(d) && d >= 0.0 && d <= hand.finger_depth))
      fail("depths[]", d, "in [0, hand.finger_depth]");
  if (!(min_width >= 0.0 && finite(min_width))) fail("min_width", min_width, ">= 0");
  if (!(width_margin >= 0.0 && hand.max_width - width_margin > min_width))
    fail("width_margin", width_margin, ">= 0 and max_width - width_margin > min_width");
  if (!(approach_sweep >= 0.0 && finite(approach_sweep)))
    fail("approach_sweep", approach_sweep, ">= 0");
  if (!(contact_tolerance >= 0.0 && finite(contact_tolerance)))
    fail("contact_tolerance", contact_tolerance, ">= 0");
  if (!(sample_spacing_voxels > 0.0 && sample_spacing_voxels <= 2.0))
    fail("sample_spacing_voxels", sample_spacing_voxels, "in (0, 2]");
  if (!(table_clearance >= 0.0 && finite(table_clearance)))
    fail("table_clearance", table_clearance, ">= 0");
  if (!finite(table_height)) fail("table_height", table_height, "finite");
  if (!(width_ramp > 0.0 && finite(width_ramp))) fail("width_ramp", width_ramp, "> 0");
  if (!(nms_radius_voxels >= 0.0 && finite(nms_radius_voxels)))
    fail("nms_radius_voxels", nms_radius_voxels, ">= 0");
  const double weights[] = {weight_antipodal, weight_support, weight_width, weight_observed};
  double sum = 0.0;
  for (double w : weights) {
    if (!(w >= 0.0 && finite(w))) fail("quality weights", w, ">= 0");
    sum += w;
  }
  if (std::abs(sum - 1.0) > 1e-6) fail("sum of the quality weights", sum, "1");
}

using detail::Candidate;
using detail::ChordProfile;
using detail::Evaluator;
using detail::kProfileStep;

AntipodalDetector::AntipodalDetector(const AntipodalOptions& options) : options_(options) {
  options_.validate();
}

AntipodalDetector::AntipodalDetector(const GraspConfig& config) : options_() {
  options_.friction_coefficient = config.friction_coefficient;
  options_.validate();
}

GraspEvaluation AntipodalDetector::evaluate(const perception::TsdfVolume& tsdf,
                                            const Pose& T_world_grasp) const {
  if (!is_valid_pose(T_world_grasp, 1e-6))
    throw InputError("antipodal evaluate: T_world_grasp is not a rigid transform");
  Evaluator ev(options_, tsdf);
  GraspEvaluation e;
  const Candidate cand{T_world_grasp.translation(), T_world_grasp.linear().col(2),
                       T_world_grasp.linear().col(1)};
  if (!ev.score(cand, &e)) return e;
  e.rejection = ev.collide(e.grasp);
  return e;
}

std::vector<Grasp> AntipodalDetector::detect(const perception::TsdfVolume& tsdf) {
  stats_ = Stats();
  Evaluator ev(options_, tsdf);
  const double h = tsdf.grid().voxel_size();
  const auto points = detail::surface_points(ev.field(), options_.surface_block,
                                             options_.table_height + options_.min_surface_height);
  stats_.surface_points = points.size();
  std::vector<Grasp> scored;
  for (Candidate cand : detail::generate_candidates(options_, points, h)) {
    ++stats_.candidates;
    cand.closing = detail::canonical_closing(cand.closing);
    GraspEvaluation e;
    ChordProfile profile;
    if (!ev.score(cand, &e, &profile)) {
      ++stats_.outcomes[static_cast<int>(e.rejection)];
      continue;
    }
    scored.push_back(e.grasp);
    // On a curved convex object the antipodal chord is the widest one: where the width profile is
    // concave, add the chord moved to the parabola's vertex as a second candidate (both are kept:
    // the moved one may collide where the original does not). Flat faces give equal widths and no
    // move.
    if (options_.refine_chords) {
      const Eigen::Matrix3d R = e.grasp.pose.linear();
      const Eigen::Vector3d shift =
          kProfileStep * h * (profile.vertex(0) * R.col(0) + profile.vertex(1) * R.col(2));
      if (shift.norm() > 1e-3) {
        ++stats_.candidates;
        GraspEvaluation m;
        if (ev.score(Candidate{e.grasp.position() + shift, R.col(2), R.col(1)}, &m))
          scored.push_back(m.grasp);
        else
          ++stats_.outcomes[static_cast<int>(m.rejection)];
      }
    }
  }
  stats_.scored = scored.size();
  sort_by_quality(&scored);

  // Greedy non-maximum suppression in quality order; the (expensive) hand check runs only for
  // candidates that no better accepted grasp suppresses, which gives the same result as checking
  // all first.
  std::vector<Grasp> out =
      detail::suppress_non_maxima(scored, options_.nms_radius_voxels * h, [&](const Grasp& g) {
        ++stats_.collision_checked;
        const GraspRejection rejection = ev.collide(g);
        if (rejection == GraspRejection::kNone) return true;
        ++stats_.outcomes[static_cast<int>(rejection)];
        return false;
      });
  stats_.accepted = out.size();
  return out;
}

}  // namespace nbvgrasp::grasp