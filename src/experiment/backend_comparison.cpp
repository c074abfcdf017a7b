#include "nbvgrasp/experiment/backend_comparison.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/grasp/grasp_detector.hpp"
#include "nbvgrasp/grasp/grasp_filter.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"
#include "nbvgrasp/physics/physics_backend.hpp"
#include "nbvgrasp/records/trial_record.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/rgbd_renderer.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::sim {
namespace {

constexpr GraspOutcomeType kAllTypes[] = {
    GraspOutcomeType::kSuccess,     GraspOutcomeType::kMissed,      GraspOutcomeType::kWrongObject,
    GraspOutcomeType::kSlipped,     GraspOutcomeType::kUnreachable, GraspOutcomeType::kCollision,
    GraspOutcomeType::kPhysicsError};

nlohmann::ordered_json stats_json(const SampleStats& s) {
  nlohmann::ordered_json j;
  j["count"] = s.count;
  j["mean"] = s.mean;
  j["median"] = s.median;
  j["max"] = s.max;
  return j;
}

std::string fixed(double v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

// "mean / median / max" of a length sample in millimetres.
std::string mm(const SampleStats& s) {
  if (s.count == 0) return "-";
  return fixed(1e3 * s.mean, 2) + " / " + fixed(1e3 * s.median, 2) + " / " + fixed(1e3 * s.max, 2);
}

}  // namespace

SampleStats sample_stats(std::vector<double> values) {
  SampleStats s;
  s.count = static_cast<int>(values.size());
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  double sum = 0.0;
  for (double v : values) sum += v;
  s.mean = sum / values.size();
  const std::size_t n = values.size();
  s.median = n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
  s.max = values.back();
  return s;
}

double cohens_kappa(int both_success, int both_fail, int first_only, int second_only) {
  if (both_success < 0 || both_fail < 0 || first_only < 0 || second_only < 0)
    throw InputError("cohens_kappa: counts must be non-negative");
  const double n = both_success + both_fail + first_only + second_only;
  if (n == 0) return std::numeric_limits<double>::quiet_NaN();
  const double po = (both_success + both_fail) / n;
  const double a_yes = (both_success + first_only) / n;   // first rater says success
  const double b_yes = (both_success + second_only) / n;  // second rater says success
  const double pe = a_yes * b_yes + (1 - a_yes) * (1 - b_yes);
  if (pe >= 1.0) return std::numeric_limits<double>::quiet_NaN();
  return (po - pe) / (1.0 - pe);
}

ComparisonSummary summarize_comparisons(const std::vector<GraspComparison>& comparisons) {
  ComparisonSummary s;
  for (int e = 0; e < 2; ++e)
    for (GraspOutcomeType t : kAllTypes) s.outcome_counts[e][to_string(t)] = 0;
  std::array<std::vector<double>, 2> slip, other, lift, settle, wall;
  for (std::size_t k = 0; k < comparisons.size(); ++k) {
    const GraspComparison& c = comparisons[k];
    if (c.runs.size() != 2)
      throw InputError("summarize_comparisons: comparison " + std::to_string(k) + " has " +
                       std::to_string(c.runs.size()) + " engine runs, expected 2");
    if (k == 0) {
      s.backends = {c.runs[0].backend, c.runs[1].backend};
    } else if (c.runs[0].backend != s.backends[0] || c.runs[1].backend != s.backends[1]) {
      throw InputError("summarize_comparisons: comparison " + std::to_string(k) +
                       " lists the engines in another order (" + c.runs[0].backend + ", " +
                       c.runs[1].backend + ")");
    }
    ++s.grasps;
    const bool a = c.runs[0].outcome.success(), b = c.runs[1].outcome.success();
    if (a && b)
      ++s.both_success;
    else if (!a && !b)
      ++s.both_fail;
    else if (a)
      ++s.first_only;
    else
      ++s.second_only;
    const std::string ta = to_string(c.runs[0].outcome.type),
                      tb = to_string(c.runs[1].outcome.type);
    if (ta == tb) ++s.same_type;
    ++s.confusion[ta][tb];
    for (int e = 0; e < 2; ++e) {
      const EngineRun& r = c.runs[e];
      ++s.outcome_counts[e][to_string(r.outcome.type)];
      if (r.outcome.success()) slip[e].push_back(r.outcome.evidence.slip);
      other[e].push_back(r.outcome.evidence.max_other_displacement);
      lift[e].push_back(r.outcome.evidence.target_lift);
      settle[e].push_back(r.settle_displacement);
      wall[e].push_back(r.wall_time);
    }
  }
  if (s.grasps > 0) {
    s.observed_agreement = double(s.both_success + s.both_fail) / s.grasps;
    const double a_yes = double(s.both_success + s.first_only) / s.grasps;
    const double b_yes = double(s.both_success + s.second_only) / s.grasps;
    s.chance_agreement = a_yes * b_yes + (1 - a_yes) * (1 - b_yes);
  }
  s.kappa = cohens_kappa(s.both_success, s.both_fail, s.first_only, s.second_only);
  for (int e = 0; e < 2; ++e) {
    s.slip[e] = sample_stats(slip[e]);
    s.other_displacement[e] = sample_stats(other[e]);
    s.target_lift[e] = sample_stats(lift[e]);
    s.settle_displacement[e] = sample_stats(settle[e]);
    s.wall_time[e] = sample_stats(wall[e]);
  }
  return s;
}

std::string comparison_to_json(const GraspComparison& c) {
  nlohmann::ordered_json j;
  j["scene_index"] = c.scene_index;
  j["scene"] = c.scene;
  j["scene_file"] = c.scene_file;
  j["grasp_index"] = c.grasp_index;
  j["target_index"] = c.target_index;
  j["grasp"] = records::pose_json(c.grasp.pose);
  j["grasp"]["width"] = c.grasp.width;
  j["grasp"]["quality"] = c.grasp.quality;
  nlohmann::ordered_json runs = nlohmann::ordered_json::object();
  for (const EngineRun& r : c.runs) {
    nlohmann::ordered_json run = records::grasp_outcome_json(r.outcome);
    run["settle_displacement"] = r.settle_displacement;
    run["wall_time"] = r.wall_time;
    runs[r.backend] = run;
  }
  j["engines"] = runs;
  if (c.runs.size() == 2) {
    j["agree"] = c.runs[0].outcome.success() == c.runs[1].outcome.success();
    j["same_type"] = c.runs[0].outcome.type == c.runs[1].outcome.type;
  }
  return j.dump();
}

std::string summary_to_json(const ComparisonSummary& s) {
  nlohmann::ordered_json j;
  j["backends"] = {s.backends[0], s.backends[1]};
  j["grasps"] = s.grasps;
  j["agreement"] = {{"both_success", s.both_success},
                    {"both_fail", s.both_fail},
                    {s.backends[0] + "_only", s.first_only},
                    {s.backends[1] + "_only", s.second_only}};
  j["observed_agreement"] = s.observed_agreement;
  j["chance_agreement"] = s.chance_agreement;
  if (std::isnan(s.kappa))
    j["kappa"] = nullptr;
  else
    j["kappa"] = s.kappa;
  j["same_outcome_type"] = s.same_type;
  nlohmann::ordered_json per;
  for (int e = 0; e < 2; ++e) {
    nlohmann::ordered_json x;
    x["outcomes"] = s.outcome_counts[e];
    x["slip"] = stats_json(s.slip[e]);
    x["other_displacement"] = stats_json(s.other_displacement[e]);
    x["target_lift"] = stats_json(s.target_lift[e]);
    x["settle_displacement"] = stats_json(s.settle_displacement[e]);
    x["wall_time"] = stats_json(s.wall_time[e]);
    per[s.backends[e]] = x;
  }
  j["engines"] = per;
  j["confusion"] = s.confusion;
  return j.dump();
}

std::string summary_to_markdown(const ComparisonSummary& s) {
  const std::string& A = s.backends[0];
  const std::string& B = s.backends[1];
  std::ostringstream md;
  md << "## Agreement of grasp outcomes: " << A << " vs " << B << " (" << s.grasps
     << " grasps)\n\n";
  md << "| | " << B << " success | " << B << " failure |\n|---|---:|---:|\n";
  md << "| **" << A << " success** | " << s.both_success << " | " << s.first_only << " |\n";
  md << "| **" << A << " failure** | " << s.second_only << " | " << s.both_fail << " |\n\n";
  md << "Cohen's kappa: " << (std::isnan(s.kappa) ? std::string("undefined") : fixed(s.kappa, 3))
     << " (observed agreement " << fixed(s.observed_agreement, 3) << ", chance "
     << fixed(s.chance_agreement, 3) << "); same outcome type: " << s.same_type << " of "
     << s.grasps << ".\n\n";
  md << "### Outcome types\n\n| outcome | " << A << " | " << B << " |\n|---|---:|---:|\n";
  for (GraspOutcomeType t : kAllTypes) {
    const std::string name = to_string(t);
    md << "| " << name << " | " << s.outcome_counts[0].at(name) << " | "
       << s.outcome_counts[1].at(name) << " |\n";
  }
  md << "\n### Outcome type confusion (rows " << A << ", columns " << B << ")\n\n| |";
  for (GraspOutcomeType t : kAllTypes) md << " " << to_string(t) << " |";
  md << "\n|---|";
  for (std::size_t k = 0; k < std::size(kAllTypes); ++k) md << "---:|";
  md << "\n";
  for (GraspOutcomeType ta : kAllTypes) {
    md << "| " << to_string(ta) << " |";
    for (GraspOutcomeType tb : kAllTypes) {
      int n = 0;
      auto it = s.confusion.find(to_string(ta));
      if (it != s.confusion.end()) {
        auto jt = it->second.find(to_string(tb));
        if (jt != it->second.end()) n = jt->second;
      }
      md << " " << n << " |";
    }
    md << "\n";
  }
  md << "\n### Displacement, slip and time (mean / median / max)\n\n| metric | " << A << " | " << B
     << " |\n|---|---|---|\n";
  md << "| slip during the hold, successful grasps (mm) | " << mm(s.slip[0]) << " | "
     << mm(s.slip[1]) << " |\n";
  md << "| largest displacement of another object (mm) | " << mm(s.other_displacement[0]) << " | "
     << mm(s.other_displacement[1]) << " |\n";
  md << "| target lift (mm) | " << mm(s.target_lift[0]) << " | " << mm(s.target_lift[1]) << " |\n";
  md << "| scene settling before the grasp (mm) | " << mm(s.settle_displacement[0]) << " | "
     << mm(s.settle_displacement[1]) << " |\n";
  auto secs = [](const SampleStats& t) {
    return t.count ? fixed(t.mean, 3) + " / " + fixed(t.median, 3) + " / " + fixed(t.max, 3) : "-";
  };
  md << "| wall time per grasp (s) | " << secs(s.wall_time[0]) << " | " << secs(s.wall_time[1])
     << " |\n";
  return md.str();
}

std::vector<Pose> planning_views(const Config& config, int count) {
  if (count < 1)
    throw InputError("planning_views: need at least one view, got " + std::to_string(count));
  std::vector<Pose> views;
  const Eigen::Vector3d c = config.workspace.center();
  for (int k = 0; k < count; ++k) {
    const double azimuth = deg_to_rad(180.0 + 360.0 * k / count);
    views.push_back(
        hemisphere_view(c, config.planner.hemisphere_radius, azimuth, deg_to_rad(50.0)));
  }
  return views;
}

std::vector<grasp::Grasp> plan_target_grasps(const Scene& scene, const ObjectCatalog& catalog,
                                             const Config& config, const std::vector<Pose>& views,
                                             int max_grasps) {
  if (scene.target_index < 0 || scene.target_index >= static_cast<int>(scene.objects.size()))
    throw InputError("plan_target_grasps: scene '" + scene.name + "' has no target object");
  const RgbdRenderer renderer(scene, catalog);
  perception::TsdfVolume tsdf(config);
  for (const Pose& T : views) {
    const RgbdFrame frame = renderer.render(T, config.camera.intrinsics, config.camera.near,
                                            config.camera.far, RenderChannels::kDepthInstance);
    tsdf.integrate(frame.depth, config.camera.intrinsics, T, config.tsdf.max_depth);
  }
  grasp::register_builtin_grasp_detectors();
  auto detector = grasp::make_grasp_detector(config.grasp.detector, config.grasp);
  const std::vector<grasp::Grasp> candidates = detector->detect(tsdf);
  const GridSpec grid = config.grid();
  const Aabb box = grasp::target_region(grid, ground_truth_target_box(scene, catalog, grid));
  std::vector<grasp::Grasp> valid = grasp::GraspFilter(config.grasp).filter(candidates, box);
  if (max_grasps >= 0 && static_cast<int>(valid.size()) > max_grasps) valid.resize(max_grasps);
  return valid;
}

GraspComparison compare_grasp(const Scene& scene, const ObjectCatalog& catalog,
                              const robot::PandaModel& robot, const Config& config,
                              const grasp::Grasp& g, const CompareOptions& options) {
  GraspComparison c;
  c.scene = scene.name;
  c.target_index = scene.target_index;
  c.grasp = g;
  const GraspExecutor executor(robot, config.execution, options.executor);
  for (const std::string& name : options.backends) {
    EngineRun run;
    run.backend = name;
    BackendSetup setup;
    setup.scene = &scene;
    setup.catalog = &catalog;
    setup.robot = &robot;
    setup.physics = config.physics;
    setup.initial_joints = robot.ready();
    setup.initial_gripper_width = robot.description().hand.max_width;
    std::unique_ptr<PhysicsBackend> backend = make_backend(name, setup);
    try {
      backend->step(options.settle_time);
      for (int i = 0; i < backend->num_objects(); ++i)
        run.settle_displacement = std::max(
            run.settle_displacement,
            translation_distance(backend->object_pose(i), scene.objects[i].T_world_object));
    } catch (const PhysicsError& e) {
      run.outcome.type = GraspOutcomeType::kPhysicsError;
      run.outcome.message = std::string("while the scene settled: ") + e.what();
      c.runs.push_back(run);
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    run.outcome = executor.execute(*backend, g.pose, g.width, scene.target_index);
    run.wall_time = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    c.runs.push_back(run);
  }
  return c;
}

}  // namespace nbvgrasp::sim
