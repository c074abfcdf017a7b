// The closed loop of the paper's Fig. 2 end to end (loop::run_trial), on both engines.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "nbvgrasp/backends/register_backends.hpp"
#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/loop/trial.hpp"
#include "nbvgrasp/physics/physics_backend.hpp"
#include "nbvgrasp/replay/recording.hpp"
#include "nbvgrasp/replay/session.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::loop {
namespace {

using sim::load_scene;
using sim::PhysicsBackend;
using sim::Scene;

namespace fs = std::filesystem;
using json = nlohmann::json;

const std::string kData = NBVGRASP_TEST_DATA_DIR;

const ObjectCatalog& catalog() {
  static const ObjectCatalog c = ObjectCatalog::load(kData + "/objects/catalog.json");
  return c;
}

const robot::PandaModel& panda() {
  static const robot::PandaModel m(robot::load_robot_description(kData + "/robots/panda.yaml"));
  return m;
}

Scene scene(const std::string& name) {
  return load_scene(kData + "/scenes/" + name + ".json", catalog());
}

// Random views that never become ready to grasp: the trial uses its whole budget of `views`.
TrialResult exploring_random_trial(int views, int candidates) {
  Config c;
  backends::register_builtin_backends();
  c.physics.backend = "ode";
  c.planner.policy = "random";
  c.planner.num_candidates = candidates;
  c.planner.max_views = views;
  c.grasp.stability_window = 15;
  TrialOptions o;
  o.seed = 3;
  return run_trial(load_scene(kData + "/scenes/occluded_soup_can.json", catalog()), catalog(),
                   panda(), c, o);
}

Config config(const std::string& backend, const std::string& policy) {
  backends::register_builtin_backends();
  Config c;
  c.physics.backend = backend;
  c.planner.policy = policy;
  return c;
}

json record_of(const TrialResult& r) { return json::parse(trial_result_to_json(r)); }

bool typed_outcome(const std::string& outcome) {
  return outcome == "success" || outcome == "abort" || outcome == "grasp-failure" ||
         outcome == "physics-error";
}

// ---- both engines: the single-view baseline on the open scene (settle, observe, grasp, lift) ----

class TrialOnEngine : public ::testing::TestWithParam<std::string> {};

TEST_P(TrialOnEngine, InitialViewTrialEndsWithATypedOutcomeAndAValidRecord) {
  const TrialResult r =
      run_trial(scene("simple_three"), catalog(), panda(), config(GetParam(), "initial"), {});
  const json j = record_of(r);
  EXPECT_TRUE(typed_outcome(j.at("outcome").get<std::string>())) << j.dump();
  EXPECT_EQ(j.at("backend"), GetParam());
  EXPECT_EQ(j.at("views"), 1);
  EXPECT_EQ(j.at("view_records").size(), 1u);
  EXPECT_GE(j.at("occlusion").get<double>(), 0.0);
  EXPECT_LE(j.at("occlusion").get<double>(), 1.0);
  EXPECT_FALSE(j.at("outcome_type").get<std::string>().empty());
  // A grasp was executed (the soup can is in full view) and physics decided its outcome.
  ASSERT_TRUE(r.grasp_executed) << j.dump();
  ASSERT_TRUE(r.grasp_outcome.has_value());
  EXPECT_GT(r.grasp_quality, Config().grasp.quality_threshold);
  EXPECT_GT(r.grasp_outcome->evidence.sim_time, 0.0);
}

TEST_P(TrialOnEngine, InjectedNanStateEndsTheTrialAsPhysicsError) {
  TrialOptions o;
  o.after_settle = [](PhysicsBackend& b) { b.inject_nan_velocity(0); };
  const TrialResult r =
      run_trial(scene("simple_three"), catalog(), panda(), config(GetParam(), "initial"), o);
  EXPECT_EQ(r.outcome, TrialOutcome::kPhysicsError) << r.message;
  EXPECT_FALSE(r.message.empty());
  EXPECT_EQ(record_of(r).at("outcome"), "physics-error");
}

INSTANTIATE_TEST_SUITE_P(Engines, TrialOnEngine, ::testing::Values("ode", "simbody"),
                         [](const auto& info) { return info.param; });

// ---- the active loop (ODE) ----

TEST(Trial, SemanticTrialOnTheOccludedSceneMovesAndRecordsEveryTick) {
  const TrialResult r =
      run_trial(scene("occluded_soup_can"), catalog(), panda(), config("ode", "semantic"), {});
  const json j = record_of(r);
  EXPECT_TRUE(typed_outcome(j.at("outcome").get<std::string>())) << j.dump();
  const int views = j.at("views").get<int>();
  ASSERT_GE(views, 2) << "the target is hidden from the initial view; the planner must move";
  EXPECT_LE(views, Config().planner.max_views);
  ASSERT_EQ(j.at("view_records").size(), static_cast<std::size_t>(views));
  EXPECT_GT(j.at("robot_time").get<double>(), 0.0);
  EXPECT_GT(j.at("path_length").get<double>(), 0.0);
  EXPECT_GT(j.at("occlusion").get<double>(), 0.7) << "the shipped occluded scene";
  // Every tick but the last re-plans x_d from gains over all candidates; the frames in between are
  // fused.
  for (int i = 0; i + 1 < views; ++i) {
    const json& v = j.at("view_records")[static_cast<std::size_t>(i)];
    EXPECT_EQ(v.at("decision").get<std::string>().rfind("move", 0), 0u) << v.at("decision");
    ASSERT_FALSE(v.at("x_d").is_null());
    EXPECT_GE(v.at("x_d").at("candidate").get<int>(), 0);
    EXPECT_FALSE(v.at("gains").empty());
    EXPECT_GT(j.at("view_records")[static_cast<std::size_t>(i + 1)].at("frames").get<int>(), 1);
  }
  ASSERT_EQ(j.at("timing").at("views").size(), static_cast<std::size_t>(views));
}

TEST(Trial, ViewsAreTicksAtThePolicyRate) {
  // k ticks at rate r: the k-th tick comes (k - 1) / r s of simulated motion after the first.
  for (const double rate : {1.0, 4.0}) {
    Config c = config("ode", "semantic");
    c.planner.rate_hz = rate;
    c.planner.max_views = 6;
    c.grasp.stability_window = 15;  // never stable: the budget ends the trial
    const TrialResult r = run_trial(scene("occluded_soup_can"), catalog(), panda(), c, {});
    ASSERT_EQ(r.views, 6) << "rate " << rate;
    for (const TickRecord& v : r.view_records)
      EXPECT_NEAR(v.time, (v.view - 1) / rate, 0.02) << "rate " << rate << ", tick " << v.view;
    EXPECT_NEAR(r.robot_time, 5.0 / rate, 0.02);
    // The camera moves between ticks at (at most) the linear velocity, without stopping.
    for (std::size_t i = 1; i < r.view_records.size(); ++i) {
      EXPECT_GT(r.view_records[i].path_length, 0.0) << "tick " << i + 1;
      EXPECT_LT(r.view_records[i].path_length, 2.2 * c.motion.linear_velocity / rate)
          << "tick " << i + 1;
    }
  }
}

TEST(Trial, NoTargetViewIsChosenNearAPoseAlreadyObserved) {
  const TrialResult r = exploring_random_trial(8, 8);
  EXPECT_EQ(r.views, 8);
  const double radius = Config().planner.reached_radius;
  for (std::size_t i = 0; i < r.view_records.size(); ++i) {
    const TickRecord& v = r.view_records[i];
    if (v.target < 0 || !v.replanned) continue;
    for (std::size_t k = 0; k <= i; ++k)
      EXPECT_GT(translation_distance(v.T_world_target, r.view_records[k].T_world_camera), radius)
          << "tick " << v.view << " chose a view within the reached radius of tick " << k + 1;
  }
}

TEST(Trial, RandomKeepsItsTargetUntilItIsReached) {
  // A new random target is drawn only once the camera has reached the current one.
  Config c = config("ode", "random");
  c.planner.max_views = 15;
  c.grasp.stability_window = 15;
  TrialOptions o;
  o.seed = 3;
  const TrialResult r = run_trial(scene("occluded_soup_can"), catalog(), panda(), c, o);
  ASSERT_EQ(r.views, 15);
  int new_targets = 0;
  for (std::size_t i = 1; i < r.view_records.size(); ++i) {
    const TickRecord& prev = r.view_records[i - 1];
    const TickRecord& v = r.view_records[i];
    if (v.target < 0) continue;
    if (v.replanned) {
      ++new_targets;
      EXPECT_LT(translation_distance(v.T_world_camera, prev.T_world_target),
                c.planner.reached_radius)
          << "tick " << v.view << " drew a new target before reaching the old one";
    } else {
      EXPECT_EQ(v.target, prev.target) << "tick " << v.view;
    }
  }
  EXPECT_GE(new_targets, 1);
}

TEST(Trial, MultiViewTrialReachesTheStabilityWindowAndExecutes) {
  // The soup can stands in the open: while the camera moves, valid grasps at the same place are
  // found in T consecutive ticks, the window is met and the grasp is executed (and holds) in
  // physics.
  Config c = config("ode", "semantic");
  const TrialResult r = run_trial(scene("simple_three"), catalog(), panda(), c, {});
  const json j = record_of(r);
  ASSERT_TRUE(r.grasp_executed) << j.dump();
  EXPECT_GE(r.views, c.grasp.stability_window);
  EXPECT_LE(r.views, c.planner.max_views);
  EXPECT_EQ(r.view_records.back().decision.rfind("grasp: stable", 0), 0u)
      << r.view_records.back().decision;
  EXPECT_EQ(r.view_records.back().stability_support, c.grasp.stability_window);
  EXPECT_EQ(r.outcome, TrialOutcome::kSuccess) << r.outcome_type << ": " << r.message;
}

TEST(Trial, QualityStabilityRuleIsRecordedAndEndsTheTrial) {
  Config c = config("ode", "semantic");
  c.grasp.stability_rule = "quality";
  c.planner.max_views = 8;
  const TrialResult r = run_trial(scene("simple_three"), catalog(), panda(), c, {});
  EXPECT_EQ(record_of(r).at("stability_rule"), "quality");
  EXPECT_LE(r.views, 8);
  EXPECT_TRUE(typed_outcome(to_string(r.outcome)));
}

TEST(Trial, GeometricBboxBoxEnclosesTheSettledTarget) {
  // The scene file holds the target 3 cm above where it comes to rest: the given box must follow
  // the settled pose, not the file's.
  Scene s = scene("simple_three");
  s.objects[static_cast<std::size_t>(s.target_index)].T_world_object.translation().z() += 0.03;
  Config c = config("ode", "geometric-bbox");
  c.planner.max_views = 1;
  const TrialResult r = run_trial(s, catalog(), panda(), c, {});
  ASSERT_TRUE(r.given_box.has_value());
  const GridSpec grid = c.grid();
  const VoxelBox settled =
      sim::ground_truth_target_box(s, catalog(), grid, r.T_world_target_settled);
  EXPECT_EQ(r.given_box->lo, settled.lo);
  EXPECT_EQ(r.given_box->hi, settled.hi);
  EXPECT_NE(sim::ground_truth_target_box(s, catalog(), grid).lo.z(), settled.lo.z())
      << "the test needs a target that moved while settling";
  // Every vertex of the settled target's render mesh lies inside the box's world bounds.
  const Aabb world = grid.box_bounds(*r.given_box);
  const auto& mesh = catalog().render_mesh(s.objects[static_cast<std::size_t>(s.target_index)].id);
  const Aabb target = mesh.transformed(r.T_world_target_settled).bounds();
  EXPECT_TRUE((target.min.array() >= world.min.array() - 1e-9).all());
  EXPECT_TRUE((target.max.array() <= world.max.array() + 1e-9).all());
}

TEST(Trial, SameInputsGiveTheSameRecordExceptTiming) {
  Config c = config("ode", "random");
  c.planner.max_views = 3;
  TrialOptions o;
  o.seed = 11;
  json a = record_of(run_trial(scene("occluded_soup_can"), catalog(), panda(), c, o));
  json b = record_of(run_trial(scene("occluded_soup_can"), catalog(), panda(), c, o));
  a.erase("timing");
  b.erase("timing");
  EXPECT_EQ(a.dump(), b.dump());
}

TEST(Trial, ViewBudgetEndsTheTrialAsAbortWhenGraspAtBudgetIsOff) {
  Config c = config("ode", "semantic");
  c.planner.max_views = 3;
  c.planner.grasp_at_budget = false;
  c.grasp.stability_window = 5;  // three views cannot satisfy it
  const TrialResult r = run_trial(scene("simple_three"), catalog(), panda(), c, {});
  EXPECT_EQ(r.outcome, TrialOutcome::kAbort);
  EXPECT_EQ(r.views, 3);
  EXPECT_FALSE(r.grasp_executed);
}

TEST(Trial, AtTheViewBudgetTheBestValidGraspIsExecuted) {
  // active_grasp's controller executes the best valid grasp when the views run out; the paper's
  // abort rate counts the trials without a valid grasp before the limit.
  Config c = config("ode", "semantic");
  c.planner.max_views = 3;
  c.grasp.stability_window = 5;
  const TrialResult r = run_trial(scene("simple_three"), catalog(), panda(), c, {});
  ASSERT_TRUE(r.grasp_executed) << record_of(r).dump();
  EXPECT_EQ(r.views, 3);
  EXPECT_EQ(
      r.view_records.back().decision.rfind("grasp: view budget exhausted; best valid grasp", 0), 0u)
      << r.view_records.back().decision;
}

TEST(Trial, RecordDirectoryGetsImagesStripAndPlyFiles) {
  const fs::path dir = fs::temp_directory_path() / "nbvgrasp_trial_test_record";
  fs::remove_all(dir);
  Config c = config("ode", "random");
  c.planner.max_views = 2;
  TrialOptions o;
  o.record_dir = dir.string();
  const TrialResult r = run_trial(scene("occluded_soup_can"), catalog(), panda(), c, o);
  for (const char* f : {"view_01_rgb.png", "view_01_depth.png", "view_01_instance.png", "strip.png",
                        "map_surface.ply", "semantic_voxels.ply", "views.ply"})
    EXPECT_TRUE(fs::exists(dir / f)) << f;
  EXPECT_EQ(fs::exists(dir / "grasp.ply"), r.grasp_executed);
  fs::remove_all(dir);
}

std::string file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

TEST(Trial, RecordedTrialReplaysToTheSameMapsAndDecisions) {
  const fs::path dir = fs::temp_directory_path() / "nbvgrasp_trial_test_replay";
  const fs::path out = fs::temp_directory_path() / "nbvgrasp_trial_test_replay_out";
  fs::remove_all(dir);
  fs::remove_all(out);
  Config c = config("ode", "semantic");
  c.planner.max_views = 6;
  TrialOptions o;
  o.seed = 4;
  o.record_dir = dir.string();
  const TrialResult r = run_trial(scene("occluded_soup_can"), catalog(), panda(), c, o);
  ASSERT_GE(r.views, 2);

  const replay::Sequence seq = replay::load_sequence(dir.string());
  const replay::SessionSetup setup =
      replay::setup_for(seq, c, "", std::nullopt, kData, std::nullopt);
  replay::ReplayOptions ro;
  ro.out_dir = out.string();
  std::ostringstream lines;
  replay::run_replay(seq, setup, ro, lines);

  // The maps, byte for byte.
  for (const char* f :
       {"map_tsdf.npy", "map_weight.npy", "semantic_labels.npy", "semantic_confidence.npy"})
    EXPECT_EQ(file_bytes(dir / f), file_bytes(out / f)) << f;
  // The same decisions, targets and valid grasps at every tick.
  std::vector<json> ticks;
  std::istringstream in(lines.str());
  for (std::string line; std::getline(in, line);) {
    const json j = json::parse(line);
    if (j.at("tick").get<bool>()) ticks.push_back(j.at("policy"));
  }
  ASSERT_EQ(ticks.size(), r.view_records.size());
  for (std::size_t i = 0; i < ticks.size(); ++i) {
    const TickRecord& v = r.view_records[i];
    const auto kind = [](const std::string& d) { return d.substr(0, d.find(':')); };
    EXPECT_EQ(kind(v.decision), kind(ticks[i].at("decision").get<std::string>()))
        << "tick " << i + 1;
    EXPECT_EQ(v.valid_grasps, static_cast<int>(ticks[i].at("valid_grasps").size()))
        << "tick " << i + 1;
    if (v.target >= 0) {
      ASSERT_FALSE(ticks[i].at("next_view").is_null()) << "tick " << i + 1;
      EXPECT_EQ(v.target_index, ticks[i].at("next_view").at("candidate").get<int>())
          << "tick " << i + 1;
    }
  }
  fs::remove_all(dir);
  fs::remove_all(out);
}

TEST(Trial, PerViewMetricsStayInRangeAndCoverageNeverShrinks) {
  Config c = config("ode", "random");
  c.planner.max_views = 3;
  c.grasp.stability_window = 15;
  TrialOptions o;
  o.seed = 5;
  o.metrics = true;
  const json j = record_of(run_trial(scene("occluded_soup_can"), catalog(), panda(), c, o));
  double previous = 0.0;
  ASSERT_EQ(j.at("view_records").size(), 3u);
  for (const json& v : j.at("view_records")) {
    const double coverage = v.at("metrics").at("target_coverage").get<double>();
    EXPECT_GE(coverage, previous);  // fused observations only add weight
    EXPECT_LE(coverage, 1.0);
    previous = coverage;
  }
  EXPECT_GT(previous, 0.0);
}

// ---- failure paths: bad inputs throw before any physics runs ----

TEST(Trial, UnknownPolicyBackendOrDetectorThrowsNamingTheRegisteredOnes) {
  EXPECT_THROW(
      run_trial(scene("simple_three"), catalog(), panda(), config("ode", "oracle-nbv"), {}),
      NotFoundError);
  EXPECT_THROW(
      run_trial(scene("simple_three"), catalog(), panda(), config("bullet", "initial"), {}),
      NotFoundError);
  Config c = config("ode", "initial");
  c.grasp.detector = "no-such-detector";
  EXPECT_THROW(run_trial(scene("simple_three"), catalog(), panda(), c, {}), NotFoundError);
}

TEST(Trial, InvalidConfigValueThrowsConfigError) {
  Config c = config("ode", "semantic");
  c.planner.alpha = 1.5;
  EXPECT_THROW(run_trial(scene("simple_three"), catalog(), panda(), c, {}), ConfigError);
  c = config("ode", "semantic");
  c.motion.linear_velocity = std::nan("");
  EXPECT_THROW(run_trial(scene("simple_three"), catalog(), panda(), c, {}), ConfigError);
}

TEST(Trial, SceneWithoutTargetThrowsInputError) {
  Scene s = scene("simple_three");
  s.target_index = -1;
  EXPECT_THROW(run_trial(s, catalog(), panda(), config("ode", "initial"), {}), InputError);
}

}  // namespace
}  // namespace nbvgrasp::loop
