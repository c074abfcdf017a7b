#include "nbvgrasp/loop/active_grasp_planner.hpp"

#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/grasp/grasp_detector.hpp"

namespace nbvgrasp::loop {
namespace {

using Clock = std::chrono::steady_clock;

double ms_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

}  // namespace

const char* to_string(TickResult::Decision decision) {
  switch (decision) {
    case TickResult::Decision::kMove:
      return "move";
    case TickResult::Decision::kGrasp:
      return "grasp";
    case TickResult::Decision::kAbort:
      return "abort";
  }
  return "unknown";
}

ActiveGraspPlanner::ActiveGraspPlanner(const Config& config, std::string target_class,
                                       std::uint64_t seed)
    : config_(config),
      target_class_(std::move(target_class)),
      grid_(config.grid()),
      tsdf_(grid_, config.tsdf.truncation_voxels * grid_.voxel_size()),
      semantic_(grid_, config.tsdf.max_depth),
      filter_(config.grasp),
      stability_(config.grasp, grid_),
      policy_rng_(make_rng(seed, "policy")) {
  config_.validate();
  perception::register_builtin_detectors();
  grasp::register_builtin_grasp_detectors();
  planning::register_builtin_policies();
  detector_ = perception::make_detector(config.detector.name, config.detector, seed);
  grasp_detector_ = grasp::make_grasp_detector(config.grasp.detector, config.grasp);
  policy_ = planning::make_policy(config.planner.policy, config);
}

ActiveGraspPlanner::~ActiveGraspPlanner() = default;

void ActiveGraspPlanner::set_candidates(std::vector<planning::ViewCandidate> candidates) {
  candidates_ = std::move(candidates);
  target_ = -1;
}

FrameResult ActiveGraspPlanner::integrate(const perception::Observation& observation) {
  const auto start = Clock::now();
  std::vector<perception::Detection> detections = detector_->detect(observation, target_class_);
  const double detect_ms = ms_between(start, Clock::now());
  FrameResult r = integrate(observation, detections);
  r.detect_ms = detect_ms;
  r.detections = std::move(detections);
  return r;
}

FrameResult ActiveGraspPlanner::integrate(const perception::Observation& observation,
                                          const std::vector<perception::Detection>& detections) {
  FrameResult r;
  const auto start = Clock::now();
  tsdf_.integrate(observation, config_.tsdf.max_depth);
  const auto semantic_start = Clock::now();
  semantic_.integrate(observation, detections, config_.detector.confidence_threshold);
  r.tsdf_ms = ms_between(start, semantic_start);
  r.semantic_ms = ms_between(semantic_start, Clock::now());
  r.detections = detections;
  return r;
}

bool ActiveGraspPlanner::excluded(const planning::ViewCandidate& c) const {
  const double r2 = config_.planner.reached_radius * config_.planner.reached_radius;
  for (const Eigen::Vector3d& p : tick_positions_)
    if ((c.T_world_camera.translation() - p).squaredNorm() <= r2) return true;
  return false;
}

TickResult ActiveGraspPlanner::tick(const Pose& T_world_camera,
                                    const GraspReachability& reachable) {
  TickResult out;
  out.tick = ++ticks_;
  out.T_world_camera = T_world_camera;
  out.semantic_voxels = semantic_.labelled_count(target_class_);
  out.b_t = semantic_.bounding_box(target_class_);

  // Grasp pipeline on the current map: detector, eq. 6 filter, the arm's reachability, stability.
  const auto grasp_start = Clock::now();
  const VoxelBox box = given_box_ ? *given_box_ : out.b_t;
  const Aabb region = grasp::target_region(grid_, box);
  // Only grasps in the box are used: the detector may skip the rest of the map.
  const std::vector<grasp::Grasp> grasps = grasp_detector_->detect_in(tsdf_, region);
  std::vector<grasp::Grasp> valid = filter_.filter(grasps, region);
  if (config_.grasp.target_contact_voxels >= 0) {
    const std::size_t in_box = valid.size();
    valid = grasp::keep_touching_label(valid, semantic_, semantic_.find_label(target_class_),
                                       config_.grasp.target_contact_voxels);
    out.off_target_grasps = static_cast<int>(in_box - valid.size());
  }
  const std::size_t eq6_valid = valid.size();
  if (reachable) valid = reachable(valid);
  const bool ready = stability_.update(valid);
  out.grasp_ms = ms_between(grasp_start, Clock::now());
  out.grasp_candidates = static_cast<int>(grasps.size());
  out.grasp_rejections = grasp_detector_->diagnostics();
  out.valid_grasps = static_cast<int>(valid.size());
  out.unreachable_grasps = static_cast<int>(eq6_valid) - static_cast<int>(valid.size());
  out.best_quality = valid.empty() ? 0.0 : valid.front().quality;
  out.stability_support = stability_.support();
  best_valid_ = valid.empty() ? std::nullopt : std::optional<grasp::Grasp>(valid.front());

  const auto grasp_or_abort = [&](const std::string& why_abort) {
    if (best_valid_) {
      out.decision = TickResult::Decision::kGrasp;
      out.grasp = best_valid_;
      out.reason = why_abort.empty() ? "best valid grasp" : why_abort + "; best valid grasp";
    } else {
      out.decision = TickResult::Decision::kAbort;
      out.reason = why_abort.empty() ? "no valid grasp on the target" : why_abort;
    }
  };

  // Single-view baselines execute their best valid grasp at once (no stability window).
  if (policy_->single_view()) {
    grasp_or_abort("");
    if (out.decision == TickResult::Decision::kAbort)
      out.reason = "no valid grasp on the target from the single view";
    return out;
  }
  if (ready) {
    out.decision = TickResult::Decision::kGrasp;
    out.grasp = stability_.candidate();
    out.reason = "stable over " + std::to_string(stability_.support()) + " ticks";
    return out;
  }
  if (out.tick >= config_.planner.max_views) {
    if (config_.planner.grasp_at_budget) {
      grasp_or_abort("view budget exhausted");
    } else {
      out.decision = TickResult::Decision::kAbort;
      out.reason = "view budget exhausted";
    }
    return out;
  }
  tick_positions_.push_back(T_world_camera.translation());
  choose_target(T_world_camera, &out);
  return out;
}

void ActiveGraspPlanner::choose_target(const Pose& T_world_camera, TickResult* out) {
  const auto start = Clock::now();
  const auto finish = [&] { out->policy_ms = ms_between(start, Clock::now()); };
  // Random keeps its x_d until the camera is there (within the reached radius).
  if (!policy_->replans_every_tick() && target_ >= 0) {
    const double d = (candidates_[static_cast<std::size_t>(target_)].T_world_camera.translation() -
                      T_world_camera.translation())
                         .norm();
    if (d > config_.planner.reached_radius) {
      out->decision = TickResult::Decision::kMove;
      out->target = target_;
      out->reason = "on the way to the current target view";
      finish();
      return;
    }
  }
  std::vector<planning::ViewCandidate> open;
  std::vector<std::size_t> open_index;
  for (std::size_t i = 0; i < candidates_.size(); ++i)
    if (!excluded(candidates_[i])) {
      open.push_back(candidates_[i]);
      open_index.push_back(i);
    }
  if (open.empty()) {
    out->decision = TickResult::Decision::kAbort;
    out->reason = "every candidate view lies within the reached radius of an earlier tick";
    finish();
    return;
  }
  planning::PolicyContext context(tsdf_, semantic_, open, policy_rng_);
  context.target_class = target_class_;
  context.views_so_far = out->tick;
  context.given_box = given_box_;
  const planning::PolicyDecision decision = policy_->next_view(context);
  finish();
  if (!decision.gains.empty()) {
    out->gains.assign(candidates_.size(), std::numeric_limits<double>::quiet_NaN());
    double best_gain = 0.0;
    for (std::size_t k = 0; k < decision.gains.size() && k < open_index.size(); ++k) {
      out->gains[open_index[k]] = decision.gains[k].combined;
      best_gain = std::max(best_gain, decision.gains[k].combined);
    }
    // active_grasp's min_gain: after T ticks nothing worth seeing is left.
    if (out->tick >= config_.grasp.stability_window && best_gain <= config_.planner.min_gain) {
      std::ostringstream why;
      why << "no open candidate has a gain above " << config_.planner.min_gain;
      // Exploration is over: the best valid grasp of this tick, if any (as active_grasp).
      if (best_valid_) {
        out->decision = TickResult::Decision::kGrasp;
        out->grasp = best_valid_;
        out->reason = why.str() + "; best valid grasp";
      } else {
        out->decision = TickResult::Decision::kAbort;
        out->reason = why.str();
      }
      return;
    }
  }
  if (decision.stop || decision.candidate < 0) {
    out->decision = TickResult::Decision::kAbort;
    out->reason = "policy stopped: " + decision.reason;
    return;
  }
  const int best = static_cast<int>(open_index[static_cast<std::size_t>(decision.candidate)]);
  // Hysteresis: the current x_d stays while the new argmax does not beat its gain by the switch
  // margin. Without it the argmax flips between far views on opposite sides as the map grows on the
  // way, and the camera oscillates near where it started.
  if (target_ >= 0 && best != target_ && !out->gains.empty()) {
    const double current = out->gains[static_cast<std::size_t>(target_)];
    const double challenger = out->gains[static_cast<std::size_t>(best)];
    if (!std::isnan(current) && challenger <= (1.0 + config_.planner.switch_margin) * current) {
      out->decision = TickResult::Decision::kMove;
      out->target = target_;
      out->reason = decision.reason + "; keeps x_d (within the switch margin)";
      return;
    }
  }
  out->replanned = best != target_;
  target_ = best;
  out->decision = TickResult::Decision::kMove;
  out->target = target_;
  out->reason = decision.reason;
}

}  // namespace nbvgrasp::loop
