#include "nbvgrasp/replay/pipeline.hpp"

#include <cmath>
#include <limits>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/loop/active_grasp_planner.hpp"
#include "nbvgrasp/robot/panda_model.hpp"

namespace nbvgrasp::replay {
namespace {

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
    : config_(validated(config)), target_class_(std::move(target_class)), seed_(seed) {
  if (target_class_.empty())
    throw InputError("the target class (text prompt) is empty: pass --target CLASS");
  planner_ = std::make_unique<loop::ActiveGraspPlanner>(config_, target_class_, seed_);
}

Pipeline::~Pipeline() = default;

bool Pipeline::single_view() const { return planner_->policy().single_view(); }

void Pipeline::set_candidates(std::vector<planning::ViewCandidate> candidates) {
  planner_->set_candidates(std::move(candidates));
}

void Pipeline::set_given_box(const VoxelBox& box) {
  given_box_ = box;
  planner_->set_given_box(box);
}

const std::vector<planning::ViewCandidate>& Pipeline::candidates() const {
  return planner_->candidates();
}
const perception::TsdfVolume& Pipeline::tsdf() const { return planner_->tsdf(); }
const perception::SemanticGrid& Pipeline::semantic() const { return planner_->semantic(); }
int Pipeline::views() const { return planner_->ticks(); }

FrameReport Pipeline::integrate(const perception::Observation& obs,
                                const std::vector<perception::Detection>& detections) {
  // Everything that the TSDF or the semantic grid would reject is checked before either changes.
  obs.intrinsics.validate();
  if (obs.depth.width != obs.intrinsics.width || obs.depth.height != obs.intrinsics.height ||
      obs.depth.data.size() != static_cast<std::size_t>(obs.depth.width) * obs.depth.height)
    throw InputError("depth image is " + std::to_string(obs.depth.width) + " x " +
                     std::to_string(obs.depth.height) + ", the intrinsics say " +
                     std::to_string(obs.intrinsics.width) + " x " +
                     std::to_string(obs.intrinsics.height));
  if (!is_valid_pose(obs.T_world_camera))
    throw InputError(
        "camera pose is not a rigid transform (non-finite or rotation not orthonormal)");
  std::vector<perception::Detection> target;
  for (std::size_t k = 0; k < detections.size(); ++k) {
    const auto& d = detections[k];
    if (d.mask.width != obs.depth.width || d.mask.height != obs.depth.height ||
        d.mask.data.size() != obs.depth.data.size())
      throw InputError("detection " + std::to_string(k) + ": mask is " +
                       std::to_string(d.mask.width) + " x " + std::to_string(d.mask.height) +
                       ", the depth image " + std::to_string(obs.depth.width) + " x " +
                       std::to_string(obs.depth.height));
    if (!(d.confidence >= 0.0 && d.confidence <= 1.0))
      throw InputError("detection " + std::to_string(k) + ": confidence must be in [0, 1]");
    // What the prompted detector of a trial returns: the target class only (as the `files`
    // detector).
    if (d.class_name == target_class_) target.push_back(d);
  }
  planner_->integrate(obs, target);
  FrameReport out = report();
  out.detections = static_cast<int>(detections.size());
  out.target_detections = static_cast<int>(target.size());
  for (const auto& d : target)
    out.fused_detections += d.confidence >= config_.detector.confidence_threshold;
  return out;
}

FrameReport Pipeline::report() const {
  const perception::TsdfVolume& tsdf = planner_->tsdf();
  const perception::SemanticGrid& semantic = planner_->semantic();
  FrameReport r;
  r.observed_voxels = tsdf.observed_count();
  r.semantic_voxels = semantic.labelled_count();
  r.target_voxels = semantic.labelled_count(target_class_);
  r.b_t = semantic.bounding_box(target_class_);
  r.tsdf_hash = fnv1a(tsdf.values().data(), tsdf.values().size() * sizeof(float));
  r.tsdf_hash = fnv1a(tsdf.weights().data(), tsdf.weights().size() * sizeof(float), r.tsdf_hash);
  r.semantic_hash =
      fnv1a(semantic.labels().data(), semantic.labels().size() * sizeof(std::int32_t));
  r.semantic_hash = fnv1a(semantic.confidences().data(),
                          semantic.confidences().size() * sizeof(float), r.semantic_hash);
  return r;
}

TickReport Pipeline::tick(const Pose& T_world_camera, const GraspReachability& reachable) {
  if (planner_->policy().needs_given_box() && !given_box_)
    throw InputError("policy " + planner_->policy().name() +
                     " needs the target's ground-truth box (given_box in meta.json); use the "
                     "semantic policy on real data");
  TickReport t;
  // The planner hands its eq. 6-valid grasps to the reachability check; what the check keeps is
  // the list the stability window sees, reported here in full.
  const loop::TickResult r =
      planner_->tick(T_world_camera, [&](const std::vector<grasp::Grasp>& valid) {
        t.valid = reachable ? reachable(valid) : valid;
        return t.valid;
      });
  t.view = r.tick;
  t.grasp_candidates = r.grasp_candidates;
  t.stability_support = planner_->stability().support();
  t.stability_window = planner_->stability().window();
  t.stable = planner_->stability().ready();
  t.stability_candidate = planner_->stability().candidate();
  t.gains = r.gains;
  t.chosen = r.decision == loop::TickResult::Decision::kMove ? r.target : -1;
  // The trial record's spelling: "move", "grasp", "abort", then ": <reason>" when there is one.
  t.decision = loop::to_string(r.decision);
  if (!r.reason.empty()) t.decision += ": " + r.reason;
  t.grasp = r.grasp;
  t.grasp_ms = r.grasp_ms;
  t.policy_ms = r.policy_ms;
  return t;
}

void Pipeline::reset() {
  std::vector<planning::ViewCandidate> candidates = planner_->candidates();
  planner_ = std::make_unique<loop::ActiveGraspPlanner>(config_, target_class_, seed_);
  planner_->set_candidates(std::move(candidates));
  if (given_box_) planner_->set_given_box(*given_box_);
}

std::vector<planning::ViewCandidate> sample_candidates(const Config& config, bool ik,
                                                       const std::string& data_dir) {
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
