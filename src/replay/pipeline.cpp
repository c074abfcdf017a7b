#include "nbvgrasp/replay/pipeline.hpp"

#include <chrono>
#include <cmath>
#include <limits>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/robot/panda_model.hpp"

namespace nbvgrasp::replay {
namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

Config validated(Config config) {
  config.validate();
  return config;
}

}  // namespace

std::uint64_t fnv1a(const void* data, std::size_t size, std::uint64_t hash) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < size; ++i) {
    hash ^= p[i];
    hash *= 1099511628211ULL;
  }
  return hash;
}

Pipeline::Pipeline(const Config& config, std::string target_class, std::uint64_t seed)
    : config_(validated(config)),
      target_class_(std::move(target_class)),
      seed_(seed),
      grid_(config_.grid()),
      tsdf_(grid_, config_.tsdf.truncation_voxels * grid_.voxel_size()),
      semantic_(grid_, config_.tsdf.max_depth),
      filter_(config_.grasp),
      stability_(config_.grasp, grid_.voxel_size()),
      policy_rng_(make_rng(seed, "policy")) {
  if (target_class_.empty()) throw InputError("the target class (text prompt) is empty: pass --target CLASS");
  grasp::register_builtin_grasp_detectors();
  planning::register_builtin_policies();
  grasp_detector_ = grasp::make_grasp_detector(config_.grasp.detector, config_.grasp);
  policy_ = planning::make_policy(config_.planner.policy, config_);
}

Pipeline::~Pipeline() = default;

bool Pipeline::single_view() const { return policy_->single_view(); }

void Pipeline::set_candidates(std::vector<planning::ViewCandidate> candidates) {
  candidates_ = std::move(candidates);
  visited_.clear();
}

FrameReport Pipeline::integrate(const perception::Observation& obs,
                                const std::vector<perception::Detection>& detections) {
  // Everything that the TSDF or the semantic grid would reject is checked before either changes.
  obs.intrinsics.validate();
  if (obs.depth.width != obs.intrinsics.width || obs.depth.height != obs.intrinsics.height ||
      obs.depth.data.size() != static_cast<std::size_t>(obs.depth.width) * obs.depth.height)
    throw InputError("depth image is " + std::to_string(obs.depth.width) + " x " + std::to_string(obs.depth.height) +
                     ", the intrinsics say " + std::to_string(obs.intrinsics.width) + " x " +
                     std::to_string(obs.intrinsics.height));
  if (!is_valid_pose(obs.T_world_camera))
    throw InputError("camera pose is not a rigid transform (non-finite or rotation not orthonormal)");
  std::vector<perception::Detection> target;
  FrameReport r;
  r.detections = static_cast<int>(detections.size());
  for (std::size_t k = 0; k < detections.size(); ++k) {
    const auto& d = detections[k];
    if (d.mask.width != obs.depth.width || d.mask.height != obs.depth.height ||
        d.mask.data.size() != obs.depth.data.size())
      throw InputError("detection " + std::to_string(k) + ": mask is " + std::to_string(d.mask.width) + " x " +
                       std::to_string(d.mask.height) + ", the depth image " + std::to_string(obs.depth.width) +
                       " x " + std::to_string(obs.depth.height));
    if (!(d.confidence >= 0.0 && d.confidence <= 1.0))
      throw InputError("detection " + std::to_string(k) + ": confidence must be in [0, 1]");
    // What the prompted detector of a trial returns: the target class only (as the `files` detector).
    if (d.class_name == target_class_) target.push_back(d);
  }
  tsdf_.integrate(obs, config_.tsdf.max_depth);
  semantic_.integrate(obs, target, config_.detector.confidence_threshold);
  FrameReport out = report();
  out.detections = r.detections;
  out.target_detections = static_cast<int>(target.size());
  for (const auto& d : target) out.fused_detections += d.confidence >= config_.detector.confidence_threshold;
  return out;
}

FrameReport Pipeline::report() const {
  FrameReport r;
  r.observed_voxels = tsdf_.observed_count();
  r.semantic_voxels = semantic_.labelled_count();
  r.target_voxels = semantic_.labelled_count(target_class_);
  r.b_t = semantic_.bounding_box(target_class_);
  r.tsdf_hash = fnv1a(tsdf_.values().data(), tsdf_.values().size() * sizeof(float));
  r.tsdf_hash = fnv1a(tsdf_.weights().data(), tsdf_.weights().size() * sizeof(float), r.tsdf_hash);
  r.semantic_hash = fnv1a(semantic_.labels().data(), semantic_.labels().size() * sizeof(std::int32_t));
  r.semantic_hash =
      fnv1a(semantic_.confidences().data(), semantic_.confidences().size() * sizeof(float), r.semantic_hash);
  return r;
}

TickReport Pipeline::tick(const Pose& /*T_world_camera*/, const GraspReachability& reachable) {
  if (policy_->needs_given_box() && !given_box_)
    throw InputError("policy " + policy_->name() +
                     " needs the target's ground-truth box (given_box in meta.json); use the semantic policy on real data");
  TickReport t;
  t.view = ++views_;
  // The trial's order (src/sim/trial.cpp): grasp detection, eq. 6 filter, stability window, then
  // grasp / abort / plan.
  const auto grasp_start = Clock::now();
  const std::vector<grasp::Grasp> grasps = grasp_detector_->detect(tsdf_);
  const VoxelBox box = given_box_ ? *given_box_ : semantic_.bounding_box(target_class_);
  std::vector<grasp::Grasp> valid = filter_.filter(grasps, grasp::target_region(grid_, box));
  if (reachable) valid = reachable(valid);
  const bool ready = stability_.update(valid);
  t.grasp_ms = ms_since(grasp_start);
  t.grasp_candidates = static_cast<int>(grasps.size());
  t.valid = valid;
  t.stability_support = stability_.support();
  t.stability_window = stability_.window();
  t.stable = ready;
  t.stability_candidate = stability_.candidate();

  if (policy_->single_view()) {
    if (valid.empty()) {
      t.decision = "abort: no valid grasp on the target from the single view";
    } else {
      t.decision = "grasp";
      t.grasp = valid.front();
    }
    return t;
  }
  if (ready) {
    t.decision = "grasp";
    t.grasp = *stability_.candidate();
    return t;
  }
  if (t.view >= config_.planner.max_views) {
    t.decision = "abort: view budget exhausted";
    return t;
  }
  const auto policy_start = Clock::now();
  // As in the trial: each candidate is chosen at most once, since the rear-side gain seen from a
  // pose does not shrink when that pose is observed again.
  std::vector<planning::ViewCandidate> open;
  std::vector<std::size_t> open_index;
  for (std::size_t i = 0; i < candidates_.size(); ++i)
    if (!visited_.count(candidates_[i].index)) {
      open.push_back(candidates_[i]);
      open_index.push_back(i);
    }
  if (open.empty()) {
    t.decision = "abort: every candidate view has been visited";
    return t;
  }
  planning::PolicyContext context(tsdf_, semantic_, open, policy_rng_);
  context.target_class = target_class_;
  context.views_so_far = t.view;
  context.given_box = given_box_;
  const planning::PolicyDecision decision = policy_->next_view(context);
  t.policy_ms = ms_since(policy_start);
  if (!decision.gains.empty()) {
    t.gains.assign(candidates_.size(), std::numeric_limits<double>::quiet_NaN());
    for (std::size_t k = 0; k < decision.gains.size() && k < open_index.size(); ++k)
      t.gains[open_index[k]] = decision.gains[k].combined;
  }
  if (decision.stop || decision.candidate < 0) {
    t.decision = "abort: policy stopped: " + decision.reason;
    return t;
  }
  t.chosen = static_cast<int>(open_index[static_cast<std::size_t>(decision.candidate)]);
  visited_.insert(candidates_[static_cast<std::size_t>(t.chosen)].index);
  t.decision = "move";
  return t;
}

void Pipeline::reset() {
  tsdf_.reset();
  semantic_.reset();
  stability_.reset();
  visited_.clear();
  views_ = 0;
  policy_rng_ = make_rng(seed_, "policy");
  policy_ = planning::make_policy(config_.planner.policy, config_);
}

std::vector<planning::ViewCandidate> sample_candidates(const Config& config, bool ik, const std::string& data_dir) {
  const planning::ViewSamplerOptions options = planning::ViewSamplerOptions::from_config(config);
  if (!ik) {
    planning::ViewSampler sampler(options, [](const Pose&, const planning::Joints&) {
      return std::optional<planning::Joints>(planning::Joints::Zero());
    });
    return sampler.sample(planning::Joints::Zero());
  }
  const robot::PandaModel panda(robot::load_robot_description(data_dir + "/robots/panda.yaml"));
  planning::ViewSampler sampler(options, [&panda](const Pose& T, const planning::Joints& seed) {
    return panda.solve_ik(T, robot::Frame::kCamera, seed);
  });
  // The trial samples from the arm's configuration at the initial view.
  const planning::ViewCandidate initial = sampler.initial_view(panda.active_grasp_start());
  return sampler.sample(initial.q);
}

}  // namespace nbvgrasp::replay
