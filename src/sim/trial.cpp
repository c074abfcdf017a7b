#include "nbvgrasp/sim/trial.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <limits>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/mesh_io.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/core/rng.hpp"
#include "nbvgrasp/eval/ground_truth.hpp"
#include "nbvgrasp/eval/reconstruction_metrics.hpp"
#include "nbvgrasp/grasp/antipodal_detector.hpp"
#include "nbvgrasp/grasp/grasp_detector.hpp"
#include "nbvgrasp/grasp/grasp_filter.hpp"
#include "nbvgrasp/perception/detector.hpp"
#include "nbvgrasp/perception/semantic_grid.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"
#include "nbvgrasp/planning/policy.hpp"
#include "nbvgrasp/planning/view_sampler.hpp"
#include "nbvgrasp/robot/cartesian_controller.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/depth_noise.hpp"
#include "nbvgrasp/sim/image_io.hpp"
#include "nbvgrasp/sim/physics_backend.hpp"
#include "nbvgrasp/sim/rgbd_renderer.hpp"
#include "nbvgrasp/sim/scene_generator.hpp"

namespace nbvgrasp::sim {

const char* to_string(TrialOutcome outcome) {
  switch (outcome) {
    case TrialOutcome::kSuccess: return "success";
    case TrialOutcome::kAbort: return "abort";
    case TrialOutcome::kGraspFailure: return "grasp-failure";
    case TrialOutcome::kPhysicsError: return "physics-error";
  }
  return "unknown";
}

VoxelBox ground_truth_target_box(const Scene& scene, const ObjectCatalog& catalog, const GridSpec& grid) {
  if (scene.target_index < 0 || scene.target_index >= static_cast<int>(scene.objects.size()))
    throw InputError("scene " + scene.name + ": no target object");
  const SceneObject& target = scene.objects[static_cast<std::size_t>(scene.target_index)];
  const Aabb box = catalog.render_mesh(target.id).transformed(target.T_world_object).bounds();
  VoxelBox out;
  out.lo = grid.voxel_of(box.min).cwiseMax(VoxelIndex::Zero());
  out.hi = grid.voxel_of(box.max).cwiseMin(VoxelIndex::Constant(grid.resolution() - 1));
  return out;
}

namespace {

using Clock = std::chrono::steady_clock;
constexpr int kOcclusionSamples = 1000;      // as SceneGeneratorOptions::occlusion_samples
constexpr int kMaxReachabilityChecks = 16;   // valid grasps IK-checked per view, best first
// Exploration motion (move_to): the arc is given up when the camera is this far behind it (m)...
constexpr double kMaxTrackingError = 0.03;
// ... and the joint-space fallback keeps its goal this far inside the joint limits (rad) where it can,
constexpr double kFallbackLimitMargin = 0.1;
// measures the camera path at this many points, caps joint speeds at this (rad/s), and tracks its
// reference with this gain (1/s).
constexpr int kFallbackPathSamples = 20;
constexpr double kFallbackJointSpeed = 0.5;
constexpr double kJointTrackingGain = 10.0;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// Everything one trial owns; the loop below is the paper's Fig. 2.
class TrialRunner {
 public:
  TrialRunner(const Scene& scene, const ObjectCatalog& catalog, const robot::PandaModel& robot,
              const Config& config, const TrialOptions& options)
      : scene_(scene),
        catalog_(catalog),
        robot_(robot),
        believed_(believed_model(robot, options)),
        config_(config),
        options_(options),
        grid_(config.grid()),
        tsdf_(grid_, config.tsdf.truncation_voxels * grid_.voxel_size()),
        semantic_(grid_, config.tsdf.max_depth),
        renderer_(scene, catalog),
        filter_(config.grasp),
        stability_(config.grasp, grid_.voxel_size()),
        noise_rng_(make_rng(options.seed, "depth_noise")),
        policy_rng_(make_rng(options.seed, "policy")) {
    config_.validate();
    if (scene.target_index < 0 || scene.target_index >= static_cast<int>(scene.objects.size()))
      throw InputError("scene " + scene.name + ": no target object");
    perception::register_builtin_detectors();
    grasp::register_builtin_grasp_detectors();
    for (int i = 1; i <= 7; ++i)
      link_radius_ = std::max(link_radius_, robot.description().link_radius("link" + std::to_string(i)));
    planning::register_builtin_policies();
    detector_ = perception::make_detector(config.detector.name, config.detector, options.seed);
    grasp_detector_ = grasp::make_grasp_detector(config.grasp.detector, config.grasp);
    policy_ = planning::make_policy(config.planner.policy, config);
    check_depth_noise_model(config.camera.depth_noise);
    instance_classes_.assign(kFirstObjectLabel + scene.objects.size(), "");
    instance_classes_[kTableLabel] = "table";
    for (std::size_t i = 0; i < scene.objects.size(); ++i)
      instance_classes_[object_label(static_cast<int>(i))] = catalog.get(scene.objects[i].id).class_name;
    if (!options.record_dir.empty()) std::filesystem::create_directories(options.record_dir);
  }

  TrialResult run() {
    const auto start = Clock::now();
    result_.scene = scene_.name;
    result_.target_class = scene_.target_class;
    result_.target_id = scene_.objects[scene_.target_index].id;
    result_.seed = options_.seed;
    result_.backend = config_.physics.backend;
    result_.policy = policy_->name();
    // Scenes generated by `scene generate` carry their measured occlusion; hand-written ones get it here,
    // from the same initial view and sampling, so every record states how hidden its target was.
    result_.occlusion = scene_.occlusion >= 0
                            ? scene_.occlusion
                            : initial_view_occlusion(scene_, catalog_, config_, scene_.target_index,
                                                     kOcclusionSamples, options_.seed, options_.mesh_cache);
    result_.config_yaml = to_yaml(config_);
    try {
      loop();
    } catch (const PhysicsError& e) {
      result_.outcome = TrialOutcome::kPhysicsError;
      result_.outcome_type = "physics-error";
      result_.message = e.what();
    }
    if (!options_.record_dir.empty()) write_map_files();
    result_.wall_time = ms_since(start) / 1000.0;
    return result_;
  }

 private:
  static robot::PandaModel believed_model(const robot::PandaModel& robot, const TrialOptions& options) {
    robot::RobotDescription d = robot.description();
    if (options.believed_T_flange_camera) d.T_hand_camera = d.T_flange_hand.inverse() * *options.believed_T_flange_camera;
    return robot::PandaModel(d);
  }

  void loop() {
    // Start: the arm at the initial view (IK from the active_grasp start configuration).
    planning::CameraIk ik = [this](const Pose& T, const planning::Joints& seed) {
      return believed_.solve_ik(T, robot::Frame::kCamera, seed);
    };
    planning::ViewSampler sampler(planning::ViewSamplerOptions::from_config(config_), ik);
    const planning::ViewCandidate initial = sampler.initial_view(robot_.active_grasp_start());

    BackendSetup setup;
    setup.scene = &scene_;
    setup.catalog = &catalog_;
    setup.robot = &robot_;
    setup.physics = config_.physics;
    setup.initial_joints = initial.q;
    setup.initial_gripper_width = robot_.description().hand.max_width;
    backend_ = make_backend(config_.physics.backend, setup);
    backend_->set_joint_positions(initial.q);
    backend_->command_joint_positions(initial.q);
    if (options_.settle_time > 0) backend_->step(options_.settle_time);
    if (options_.after_settle) options_.after_settle(*backend_);

    if (options_.metrics) compute_ground_truth_of_settled_scene();
    candidates_ = sampler.sample(backend_->joint_positions());
    if (policy_->needs_given_box()) given_box_ = ground_truth_target_box(scene_, catalog_, grid_);

    ViewRecord first;
    first.view = 1;
    first.candidate = initial.index;
    first.T_world_camera_planned = initial.T_world_camera;
    if (policy_->start_view() == planning::StartView::kTop) {
      const planning::ViewCandidate top = sampler.top_view(backend_->joint_positions());
      first.candidate = top.index;
      first.T_world_camera_planned = top.T_world_camera;
      visited_.insert(top.index);
      move_to(top.T_world_camera, &first);
    }
    arrive(&first);

    while (true) {
      ViewRecord& view = result_.view_records.back();
      result_.views = view.view;
      // On arrival: grasp detection, eq. 6 filter, stability window.
      const auto grasp_start = Clock::now();
      const std::vector<grasp::Grasp> grasps = grasp_detector_->detect(tsdf_);
      const VoxelBox box = given_box_ ? *given_box_ : semantic_.bounding_box(scene_.target_class);
      const std::vector<grasp::Grasp> valid =
          reachable(filter_.filter(grasps, grasp::target_region(grid_, box)), &view);
      const bool ready = stability_.update(valid);
      view.grasp_ms = ms_since(grasp_start);
      result_.compute_time += view.grasp_ms / 1000.0;
      view.grasp_candidates = static_cast<int>(grasps.size());
      // Why the analytic detector rejected its closing lines: the first question when a trial aborts.
      if (const auto* antipodal = dynamic_cast<const grasp::AntipodalDetector*>(grasp_detector_.get())) {
        const auto& stats = antipodal->last_stats();
        view.grasp_rejections.clear();
        for (std::size_t k = 1; k < stats.outcomes.size(); ++k)
          if (stats.outcomes[k] > 0)
            view.grasp_rejections.emplace_back(grasp::to_string(static_cast<grasp::GraspRejection>(k)),
                                               stats.outcomes[k]);
      }
      view.valid_grasps = static_cast<int>(valid.size());
      view.best_quality = valid.empty() ? 0.0 : valid.front().quality;
      view.stability_support = stability_.support();

      if (policy_->single_view()) {
        if (valid.empty()) return abort_trial(&view, "no valid grasp on the target from the single view");
        return execute(&view, valid.front());
      }
      if (ready) return execute(&view, *stability_.candidate());
      if (view.view >= config_.planner.max_views) return abort_trial(&view, "view budget exhausted");

      const auto policy_start = Clock::now();
      // Rear-side gain seen from the current pose does not shrink when that pose is observed again (the
      // voxels behind the surface stay hidden from it), so without this the argmax can stall on the
      // view the arm is already at; each candidate is therefore visited at most once.
      std::vector<planning::ViewCandidate> open;
      std::vector<std::size_t> open_index;
      for (std::size_t i = 0; i < candidates_.size(); ++i)
        if (!visited_.count(candidates_[i].index)) {
          open.push_back(candidates_[i]);
          open_index.push_back(i);
        }
      if (open.empty()) return abort_trial(&view, "every candidate view has been visited");
      planning::PolicyContext context(tsdf_, semantic_, open, policy_rng_);
      context.target_class = scene_.target_class;
      context.views_so_far = view.view;
      context.given_box = given_box_;
      const planning::PolicyDecision decision = policy_->next_view(context);
      view.policy_ms = ms_since(policy_start);
      result_.compute_time += view.policy_ms / 1000.0;
      if (decision.stop || decision.candidate < 0)
        return abort_trial(&view, "policy stopped: " + decision.reason);
      // Gains are logged per entry of the full candidate list (NaN = visited, not evaluated).
      if (!decision.gains.empty()) {
        view.gains.assign(candidates_.size(), std::numeric_limits<double>::quiet_NaN());
        for (std::size_t k = 0; k < decision.gains.size() && k < open_index.size(); ++k)
          view.gains[open_index[k]] = decision.gains[k].combined;
      }
      view.chosen = static_cast<int>(open_index[static_cast<std::size_t>(decision.candidate)]);
      view.decision = "move";

      const planning::ViewCandidate& next = candidates_[static_cast<std::size_t>(view.chosen)];
      visited_.insert(next.index);
      ViewRecord record;
      record.view = view.view + 1;
      record.candidate = next.index;
      record.T_world_camera_planned = next.T_world_camera;
      move_to(next.T_world_camera, &record);
      arrive(&record);
    }
  }

  // Ground truth where the engine settled the objects (they may have moved from the scene file's poses).
  void compute_ground_truth_of_settled_scene() {
    std::vector<eval::PosedMesh> posed;
    for (int i = 0; i < backend_->num_objects(); ++i)
      posed.push_back({&catalog_.render_mesh(scene_.objects[static_cast<std::size_t>(i)].id), backend_->object_pose(i)});
    eval::GroundTruthOptions gt;
    gt.sdf_band = std::max(gt.sdf_band, tsdf_.truncation());
    truth_ = eval::compute_ground_truth(eval::SceneGeometry(posed, true, 0.0, options_.mesh_cache), grid_, gt);
  }

  // The grasp detector checks the hand only; a low side grasp can still put the wrist (link 6, 7) into
  // the table. Every segment between consecutive joint origins, thickened by the largest link radius of
  // the robot description (the engines' capsules), must stay above the table top.
  bool arm_clears_table(const robot::Joints& q) const {
    constexpr double kClearance = 0.005;
    const std::array<Pose, 8> frames = believed_.link_poses(q);
    for (std::size_t i = 1; i < frames.size(); ++i)
      if (std::min(frames[i - 1].translation().z(), frames[i].translation().z()) < link_radius_ + kClearance)
        return false;
    return true;
  }

  // Valid grasps the believed arm can reach (transit end above the pregrasp, pregrasp and grasp, either of the hand's two symmetric
  // orientations), best first. Without it the best-quality grasp often approaches from beyond the
  // object toward the robot and the trial ends unreachable although reachable grasps were found.
  std::vector<grasp::Grasp> reachable(std::vector<grasp::Grasp> valid, ViewRecord* view) const {
    std::vector<grasp::Grasp> out;
    const robot::Joints q_now = backend_->joint_positions();
    robot::IkOptions o;
    o.seed = 0;
    int checked = 0;
    for (const grasp::Grasp& g : valid) {
      if (checked++ >= kMaxReachabilityChecks) break;
      for (double flip : {0.0, M_PI}) {
        const Pose G = g.pose * Eigen::AngleAxisd(flip, Eigen::Vector3d::UnitZ());
        const auto [A, P] = grasp_approach_poses(G, config_.execution);
        const auto qa = believed_.solve_ik(A, robot::Frame::kTcp, q_now, o);
        const auto qp = qa ? believed_.solve_ik(P, robot::Frame::kTcp, *qa, o) : std::nullopt;
        const auto qg = qp ? believed_.solve_ik(G, robot::Frame::kTcp, *qp, o) : std::nullopt;
        if (qg && arm_clears_table(*qp) && arm_clears_table(*qg)) {
          out.push_back(g);
          break;
        }
      }
    }
    view->unreachable_grasps = static_cast<int>(std::min<std::size_t>(valid.size(), kMaxReachabilityChecks) -
                                                out.size());
    return out;
  }

  // Drives the camera along the view hemisphere to `target` with the Cartesian velocity controller,
  // fusing frames at the configured rate. The path is planned from the believed camera pose. When the
  // arc cannot be tracked (the camera falls more than kMaxTrackingError behind the reference, e.g.
  // a joint pinned at its limit), the rest of the move runs in joint space to an IK solution of the
  // target, at a pace that keeps the camera near the configured linear speed.
  void move_to(const Pose& target, ViewRecord* record) {
    const Eigen::Vector3d center = config_.workspace.center();
    const Pose start = believed_.forward(backend_->joint_positions(), robot::Frame::kCamera);
    const robot::HemisphereArc arc(center, start, target);
    const double v = config_.motion.linear_velocity;
    const double duration =
        std::max(arc.length() / v, arc.rotation_angle() / config_.motion.angular_velocity);
    const double speed = duration > 0 ? arc.length() / duration : 0.0;
    robot::CartesianControllerOptions copt;
    copt.max_linear_speed = std::max(2.0 * v, 1e-3);
    copt.max_angular_speed = 2.0 * config_.motion.angular_velocity;
    const robot::CartesianVelocityController controller(believed_, robot::Frame::kCamera, copt);
    const double dt = options_.control_period;
    const double frame_period = config_.motion.frame_rate > 0 ? 1.0 / config_.motion.frame_rate : 0.0;
    double t = 0.0;
    double next_frame = frame_period;
    const double t0 = backend_->time();
    record->motion_mode = "cartesian";
    while (true) {
      const double fraction = duration > 0 ? std::min(t / duration, 1.0) : 1.0;
      const Pose reference = arc.at_fraction(fraction);
      const robot::Twist ff = fraction < 1.0 ? arc.velocity(fraction * arc.length(), speed) : robot::Twist::Zero();
      const robot::Joints q = backend_->joint_positions();
      const Pose now = believed_.forward(q, robot::Frame::kCamera);
      if (translation_distance(now, reference) > kMaxTrackingError) break;  // lost the arc
      backend_->command_joint_velocities(controller.joint_velocities(q, reference, dt, ff));
      step_and_fuse(dt, &t, &next_frame, frame_period, fraction < 1.0, record);
      if (fraction >= 1.0) {
        if (camera_at(target)) break;
        if (t > duration + 3.0) break;  // arrived as well as the arm can
      }
    }
    if (!camera_at(target)) move_in_joint_space(target, record, &t, &next_frame, frame_period);
    backend_->command_joint_positions(backend_->joint_positions());
    record->motion_time = backend_->time() - t0;
    result_.robot_time += record->motion_time;
  }

  // The believed camera is at `target` within 2 mm and 1 degree.
  bool camera_at(const Pose& target) const {
    const Pose now = believed_.forward(backend_->joint_positions(), robot::Frame::kCamera);
    return translation_distance(now, target) < 0.002 && rotation_distance(now, target) < deg_to_rad(1.0);
  }

  // The fallback of move_to: a straight line in joint space to an IK solution of `target` (kept
  // away from the joint limits where one exists), timed so that the camera's path, measured along the
  // line, runs at the configured linear speed and no joint exceeds kFallbackJointSpeed.
  void move_in_joint_space(const Pose& target, ViewRecord* record, double* t, double* next_frame,
                           double frame_period) {
    const robot::Joints q0 = backend_->joint_positions();
    robot::IkOptions o;
    o.limit_margin = kFallbackLimitMargin;
    std::optional<robot::Joints> goal = believed_.solve_ik(target, robot::Frame::kCamera, q0, o);
    if (!goal) goal = believed_.solve_ik(target, robot::Frame::kCamera, q0);
    if (!goal) return;  // the record keeps the reached pose
    record->motion_mode = "joint";
    double length = 0.0;
    Eigen::Vector3d prev = believed_.forward(q0, robot::Frame::kCamera).translation();
    for (int k = 1; k <= kFallbackPathSamples; ++k) {
      const robot::Joints qk = q0 + (*goal - q0) * (static_cast<double>(k) / kFallbackPathSamples);
      const Eigen::Vector3d p = believed_.forward(qk, robot::Frame::kCamera).translation();
      length += (p - prev).norm();
      prev = p;
    }
    const double duration = std::max({length / config_.motion.linear_velocity,
                                      (*goal - q0).cwiseAbs().maxCoeff() / kFallbackJointSpeed, options_.control_period});
    const double dt = options_.control_period;
    double s = 0.0;
    while (s < duration + 2.0) {
      const double f = std::min(s / duration, 1.0);
      const robot::Joints q_ref = q0 + (*goal - q0) * f;
      const robot::Joints ff = f < 1.0 ? robot::Joints((*goal - q0) / duration) : robot::Joints::Zero();
      const robot::Joints q = backend_->joint_positions();
      backend_->command_joint_velocities(ff + kJointTrackingGain * (q_ref - q));
      step_and_fuse(dt, t, next_frame, frame_period, f < 1.0, record);
      s += dt;
      if (f >= 1.0 && (backend_->joint_positions() - *goal).cwiseAbs().maxCoeff() < 1e-3) break;
    }
  }

  void step_and_fuse(double dt, double* t, double* next_frame, double frame_period, bool moving,
                     ViewRecord* record) {
    backend_->step(dt);
    *t += dt;
    if (frame_period > 0 && *t + 1e-9 >= *next_frame && moving) {
      integrate_frame(record, nullptr);
      *next_frame += frame_period;
    }
  }

  // The arrival frame of a view: integrated like the others, then kept for the record.
  void arrive(ViewRecord* record) {
    record->T_world_camera_reached = believed_.forward(backend_->joint_positions(), robot::Frame::kCamera);
    RgbdFrame frame;
    record->detections = integrate_frame(record, &frame);
    record->semantic_voxels = semantic_.labelled_count(scene_.target_class);
    record->b_t = semantic_.bounding_box(scene_.target_class);
    if (truth_)
      record->metrics_json =
          eval::evaluate_reconstruction(*truth_, scene_.target_index, tsdf_, &semantic_, scene_.target_class)
              .to_json();
    if (!options_.record_dir.empty()) write_view_images(*record, frame);
    result_.view_records.push_back(*record);
  }

  // Renders the true camera (the engine's hand pose), fuses it with the believed pose. Returns the
  // number of target detections.
  int integrate_frame(ViewRecord* record, RgbdFrame* keep) {
    for (int i = 0; i < backend_->num_objects(); ++i) renderer_.set_object_pose(i, backend_->object_pose(i));
    const Pose T_true = backend_->hand_pose() * robot_.description().T_hand_camera;
    const Pose T_believed = believed_.forward(backend_->joint_positions(), robot::Frame::kCamera);
    const auto render_start = Clock::now();
    RgbdFrame frame = renderer_.render(T_true, config_.camera.intrinsics, config_.camera.near, config_.camera.far,
                                       keep ? RenderChannels::kAll : RenderChannels::kDepthInstance);
    apply_depth_noise(frame.depth, config_.camera.depth_noise, frame.intrinsics, noise_rng_);
    record->render_ms += ms_since(render_start);
    // The images move into the observation and back: a copy of three VGA images costs more than the
    // TSDF update itself.
    const auto start = Clock::now();
    perception::Observation obs;
    obs.depth = std::move(frame.depth);
    obs.rgb = std::move(frame.rgb);
    obs.instance = std::move(frame.instance);
    // The class names are lent to the observation, not copied, and handed back on every exit.
    struct ClassesLoan {
      std::vector<std::string>& owner;
      std::vector<std::string>& borrower;
      ~ClassesLoan() { owner.swap(borrower); }
    } loan{instance_classes_, obs.instance_classes};
    obs.instance_classes.swap(instance_classes_);
    obs.intrinsics = frame.intrinsics;
    obs.T_world_camera = T_believed;
    const std::vector<perception::Detection> detections = detector_->detect(obs, scene_.target_class);
    const auto tsdf_start = Clock::now();
    record->detect_ms += std::chrono::duration<double, std::milli>(tsdf_start - start).count();
    tsdf_.integrate(obs, config_.tsdf.max_depth);
    const auto semantic_start = Clock::now();
    record->tsdf_ms += std::chrono::duration<double, std::milli>(semantic_start - tsdf_start).count();
    semantic_.integrate(obs, detections, config_.detector.confidence_threshold);
    record->semantic_ms += ms_since(semantic_start);
    const double ms = ms_since(start);
    record->integrate_ms += ms;
    result_.compute_time += ms / 1000.0;
    ++record->frames_integrated;
    if (keep) {
      last_detections_ = detections;
      frame.depth = std::move(obs.depth);
      frame.rgb = std::move(obs.rgb);
      frame.instance = std::move(obs.instance);
      *keep = std::move(frame);
    }
    return static_cast<int>(detections.size());
  }

  void execute(ViewRecord* view, const grasp::Grasp& g) {
    view->decision = "grasp";
    result_.grasp_executed = true;
    result_.grasp_pose = g.pose;
    result_.grasp_width = g.width;
    result_.grasp_quality = g.quality;
    const GraspExecutor executor(robot_, config_.execution);
    const GraspOutcome outcome = executor.execute(*backend_, g.pose, g.width, scene_.target_index);
    result_.grasp_outcome = outcome;
    result_.outcome_type = to_string(outcome.type);
    result_.message = outcome.message;
    if (outcome.success()) result_.outcome = TrialOutcome::kSuccess;
    else if (outcome.type == GraspOutcomeType::kPhysicsError) result_.outcome = TrialOutcome::kPhysicsError;
    else result_.outcome = TrialOutcome::kGraspFailure;
  }

  void abort_trial(ViewRecord* view, const std::string& why) {
    view->decision = "abort: " + why;
    result_.outcome = TrialOutcome::kAbort;
    result_.outcome_type = "abort";
    result_.message = why;
  }

  // ---- recording ----
  std::string record_path(const std::string& name) const { return options_.record_dir + "/" + name; }

  void write_view_images(const ViewRecord& record, const RgbdFrame& frame) {
    std::ostringstream prefix;
    prefix << "view_" << std::setw(2) << std::setfill('0') << record.view;
    write_rgb_png(record_path(prefix.str() + "_rgb.png"), frame.rgb);
    write_depth_png_mm(record_path(prefix.str() + "_depth.png"), frame.depth);
    write_instance_png(record_path(prefix.str() + "_instance.png"), frame.instance);
    // Strip tile (paper Fig. 7): RGB at half size with detections tinted green.
    RgbImage tile(frame.rgb.width / 2, frame.rgb.height / 2);
    for (int v = 0; v < tile.height; ++v)
      for (int u = 0; u < tile.width; ++u) {
        Rgb c = frame.rgb.at(2 * u, 2 * v);
        for (const auto& d : last_detections_)
          if (d.confidence >= config_.detector.confidence_threshold && d.mask.at(2 * u, 2 * v))
            c = Rgb{static_cast<std::uint8_t>(c[0] / 2), static_cast<std::uint8_t>(127 + c[1] / 2),
                    static_cast<std::uint8_t>(c[2] / 2)};
        tile.at(u, v) = c;
      }
    strip_tiles_.push_back(std::move(tile));
  }

  void write_map_files() {
    tsdf_.write_surface_ply(record_path("map_surface.ply"));
    tsdf_.write_point_cloud_ply(record_path("map_points.ply"));
    tsdf_.write_npy(record_path("map"));
    semantic_.write_ply(record_path("semantic_voxels.ply"));
    semantic_.write_npy(record_path("semantic"));
    std::vector<Eigen::Vector3d> points;
    std::vector<Eigen::Matrix<std::uint8_t, 3, 1>> colors;
    for (const auto& c : candidates_) {
      points.push_back(c.T_world_camera.translation());
      colors.emplace_back(150, 150, 150);
    }
    for (const auto& v : result_.view_records) {
      points.push_back(v.T_world_camera_reached.translation());
      colors.emplace_back(255, 40, 40);
    }
    write_point_cloud_ply(record_path("views.ply"), points, colors);
    if (result_.grasp_executed) {
      // The executed grasp as points along its fingers: a marker any 3D viewer shows.
      std::vector<Eigen::Vector3d> g;
      std::vector<Eigen::Matrix<std::uint8_t, 3, 1>> gc;
      for (int side : {-1, 1})
        for (int k = 0; k <= 20; ++k)
          g.push_back(result_.grasp_pose * Eigen::Vector3d(0, side * result_.grasp_width / 2, -0.05 + 0.05 * k / 20.0)),
              gc.emplace_back(40, 220, 40);
      for (int k = 0; k <= 20; ++k)
        g.push_back(result_.grasp_pose * Eigen::Vector3d(0, 0, -0.05 - 0.05 * k / 20.0)), gc.emplace_back(40, 220, 40);
      write_point_cloud_ply(record_path("grasp.ply"), g, gc);
    }
    if (!strip_tiles_.empty()) {
      const int w = strip_tiles_.front().width, h = strip_tiles_.front().height;
      RgbImage strip(w * static_cast<int>(strip_tiles_.size()), h);
      for (std::size_t i = 0; i < strip_tiles_.size(); ++i)
        for (int v = 0; v < h; ++v)
          for (int u = 0; u < w; ++u) strip.at(static_cast<int>(i) * w + u, v) = strip_tiles_[i].at(u, v);
      write_rgb_png(record_path("strip.png"), strip);
    }
  }

  const Scene& scene_;
  const ObjectCatalog& catalog_;
  const robot::PandaModel& robot_;
  const robot::PandaModel believed_;
  Config config_;
  TrialOptions options_;
  GridSpec grid_;
  perception::TsdfVolume tsdf_;
  perception::SemanticGrid semantic_;
  RgbdRenderer renderer_;
  grasp::GraspFilter filter_;
  grasp::StabilityWindow stability_;
  Rng noise_rng_;
  Rng policy_rng_;
  std::unique_ptr<perception::Detector> detector_;
  std::unique_ptr<grasp::GraspDetector> grasp_detector_;
  std::unique_ptr<planning::Policy> policy_;
  std::unique_ptr<PhysicsBackend> backend_;
  std::vector<planning::ViewCandidate> candidates_;
  std::set<int> visited_;  ///< ViewCandidate::index of every view travelled to
  std::optional<VoxelBox> given_box_;
  std::optional<eval::GroundTruthVolume> truth_;  ///< TrialOptions::metrics only
  std::vector<std::string> instance_classes_;
  double link_radius_ = 0.0;  // largest link capsule radius of the robot description (m)
  std::vector<perception::Detection> last_detections_;
  std::vector<RgbImage> strip_tiles_;
  TrialResult result_;
};

nlohmann::json pose_json(const Pose& T) {
  const Eigen::Vector4d q = quat_xyzw(T);
  const Eigen::Vector3d p = T.translation();
  return {{"position", {p.x(), p.y(), p.z()}}, {"quaternion", {q[0], q[1], q[2], q[3]}}};
}

nlohmann::json box_json(const VoxelBox& b) {
  if (b.empty()) return nullptr;
  return {{"lo", {b.lo.x(), b.lo.y(), b.lo.z()}}, {"hi", {b.hi.x(), b.hi.y(), b.hi.z()}}, {"voxels", b.count()}};
}

}  // namespace

TrialResult run_trial(const Scene& scene, const ObjectCatalog& catalog, const robot::PandaModel& robot,
                      const Config& config, const TrialOptions& options) {
  TrialRunner runner(scene, catalog, robot, config, options);
  return runner.run();
}

std::string trial_result_to_json(const TrialResult& r) {
  nlohmann::ordered_json j;
  j["scene"] = r.scene;
  j["target"] = {{"class", r.target_class}, {"id", r.target_id}};
  j["seed"] = r.seed;
  j["backend"] = r.backend;
  j["policy"] = r.policy;
  j["outcome"] = to_string(r.outcome);
  j["outcome_type"] = r.outcome_type;
  j["message"] = r.message;
  j["views"] = r.views;
  j["robot_time"] = r.robot_time;
  j["occlusion"] = r.occlusion;
  if (r.grasp_executed) {
    j["grasp"] = {{"pose", pose_json(r.grasp_pose)}, {"width", r.grasp_width}, {"quality", r.grasp_quality}};
    if (r.grasp_outcome) j["grasp_outcome"] = nlohmann::json::parse(grasp_outcome_to_json(*r.grasp_outcome));
  } else {
    j["grasp"] = nullptr;
  }
  nlohmann::ordered_json views = nlohmann::ordered_json::array();
  for (const auto& v : r.view_records) {
    nlohmann::ordered_json jv;
    jv["view"] = v.view;
    jv["candidate"] = v.candidate;
    jv["camera_planned"] = pose_json(v.T_world_camera_planned);
    jv["camera_reached"] = pose_json(v.T_world_camera_reached);
    jv["frames"] = v.frames_integrated;
    jv["motion_time"] = v.motion_time;
    jv["motion_mode"] = v.motion_mode;
    jv["detections"] = v.detections;
    jv["semantic_voxels"] = v.semantic_voxels;
    jv["b_t"] = box_json(v.b_t);
    jv["grasp_candidates"] = v.grasp_candidates;
    jv["valid_grasps"] = v.valid_grasps;
    jv["unreachable_grasps"] = v.unreachable_grasps;
    if (!v.grasp_rejections.empty()) {
      nlohmann::ordered_json rj;
      for (const auto& [why, n] : v.grasp_rejections) rj[why] = n;
      jv["grasp_rejections"] = rj;
    }
    if (!v.metrics_json.empty()) jv["metrics"] = nlohmann::ordered_json::parse(v.metrics_json);
    jv["best_quality"] = v.best_quality;
    jv["stability_support"] = v.stability_support;
    jv["chosen"] = v.chosen;
    jv["gains"] = v.gains;
    jv["decision"] = v.decision;
    views.push_back(jv);
  }
  j["view_records"] = views;
  j["config"] = r.config_yaml;
  // Wall-clock measurements: the only part of the record that differs between identical runs.
  nlohmann::ordered_json timing;
  timing["compute_time"] = r.compute_time;
  timing["search_time"] = r.search_time();
  timing["wall_time"] = r.wall_time;
  nlohmann::ordered_json per_view = nlohmann::ordered_json::array();
  for (const auto& v : r.view_records)
    per_view.push_back({{"render_ms", v.render_ms},
                        {"integrate_ms", v.integrate_ms},
                        {"detect_ms", v.detect_ms},
                        {"tsdf_ms", v.tsdf_ms},
                        {"semantic_ms", v.semantic_ms},
                        {"grasp_ms", v.grasp_ms},
                        {"policy_ms", v.policy_ms},
                        {"planner_ms", v.integrate_ms + v.grasp_ms + v.policy_ms}});
  timing["views"] = per_view;
  j["timing"] = timing;
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace nbvgrasp::sim
