// The closed loop of the paper's Fig. 2 end to end (sim::run_trial), on both engines.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "nbvgrasp/backends/register_backends.hpp"
#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/physics_backend.hpp"
#include "nbvgrasp/sim/scene.hpp"
#include "nbvgrasp/sim/trial.hpp"

namespace nbvgrasp::sim {
namespace {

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

Scene scene(const std::string& name) { return load_scene(kData + "/scenes/" + name + ".json", catalog()); }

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
  return run_trial(load_scene(kData + "/scenes/occluded_soup_can.json", catalog()), catalog(), panda(), c, o);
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
  return outcome == "success" || outcome == "abort" || outcome == "grasp-failure" || outcome == "physics-error";
}

// ---- both engines: the single-view baseline on the open scene (settle, observe, grasp, lift) ----

class TrialOnEngine : public ::testing::TestWithParam<std::string> {};

TEST_P(TrialOnEngine, InitialViewTrialEndsWithATypedOutcomeAndAValidRecord) {
  const TrialResult r = run_trial(scene("simple_three"), catalog(), panda(), config(GetParam(), "initial"), {});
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
  const TrialResult r = run_trial(scene("simple_three"), catalog(), panda(), config(GetParam(), "initial"), o);
  EXPECT_EQ(r.outcome, TrialOutcome::kPhysicsError) << r.message;
  EXPECT_FALSE(r.message.empty());
  EXPECT_EQ(record_of(r).at("outcome"), "physics-error");
}

INSTANTIATE_TEST_SUITE_P(Engines, TrialOnEngine, ::testing::Values("ode", "simbody"),
                         [](const auto& info) { return info.param; });

// ---- the active loop (ODE) ----

TEST(Trial, SemanticTrialOnTheOccludedSceneMovesAndRecordsEveryView) {
  const TrialResult r = run_trial(scene("occluded_soup_can"), catalog(), panda(), config("ode", "semantic"), {});
  const json j = record_of(r);
  EXPECT_TRUE(typed_outcome(j.at("outcome").get<std::string>())) << j.dump();
  const int views = j.at("views").get<int>();
  ASSERT_GE(views, 2) << "the target is hidden from the initial view; the planner must move";
  EXPECT_LE(views, Config().planner.max_views);
  ASSERT_EQ(j.at("view_records").size(), static_cast<std::size_t>(views));
  EXPECT_GT(j.at("robot_time").get<double>(), 0.0);
  EXPECT_GT(j.at("occlusion").get<double>(), 0.7) << "the shipped occluded scene";
  // Every move: gains over all candidates logged, a chosen candidate, frames fused on the way.
  for (int i = 0; i + 1 < views; ++i) {
    const json& v = j.at("view_records")[static_cast<std::size_t>(i)];
    EXPECT_EQ(v.at("decision"), "move");
    EXPECT_GE(v.at("chosen").get<int>(), 0);
    EXPECT_FALSE(v.at("gains").empty());
    EXPECT_GT(j.at("view_records")[static_cast<std::size_t>(i + 1)].at("frames").get<int>(), 1);
  }
  ASSERT_EQ(j.at("timing").at("views").size(), static_cast<std::size_t>(views));
}

TEST(Trial, NoCandidateViewIsVisitedTwice) {
  // The random policy with few candidates would repeat one within a few draws without the rule.
  const TrialResult r = exploring_random_trial(6, 8);
  EXPECT_EQ(r.views, 6);
  std::set<int> seen;
  for (const ViewRecord& v : r.view_records)
    if (v.candidate >= 0) {
      EXPECT_TRUE(seen.insert(v.candidate).second) << "candidate " << v.candidate;
    }
}

TEST(Trial, EveryPlannedViewIsReachedEvenWhenTheArcCannotBeTracked) {
  // From the initial view (the arm folded, shoulder joint at its limit) several hemisphere arcs
  // cannot be tracked; those moves finish in joint space, and every view is reached.
  const TrialResult r = exploring_random_trial(8, Config().planner.num_candidates);
  ASSERT_EQ(r.views, 8);
  int joint_moves = 0;
  for (std::size_t i = 1; i < r.view_records.size(); ++i) {
    const ViewRecord& v = r.view_records[i];
    EXPECT_LT(translation_distance(v.T_world_camera_reached, v.T_world_camera_planned), 0.005)
        << "view " << v.view << " (" << v.motion_mode << ")";
    EXPECT_LT(rotation_distance(v.T_world_camera_reached, v.T_world_camera_planned), deg_to_rad(2.0))
        << "view " << v.view;
    EXPECT_TRUE(v.motion_mode == "cartesian" || v.motion_mode == "joint") << v.motion_mode;
    joint_moves += v.motion_mode == "joint" ? 1 : 0;
  }
  EXPECT_GE(joint_moves, 1) << "this scene and seed exercise the fallback";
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

TEST(Trial, ViewBudgetEndsTheTrialAsAbort) {
  Config c = config("ode", "semantic");
  c.planner.max_views = 1;
  c.grasp.stability_window = 5;  // a single view cannot satisfy it
  const TrialResult r = run_trial(scene("occluded_soup_can"), catalog(), panda(), c, {});
  EXPECT_EQ(r.outcome, TrialOutcome::kAbort);
  EXPECT_EQ(r.views, 1);
  EXPECT_FALSE(r.grasp_executed);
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
  EXPECT_THROW(run_trial(scene("simple_three"), catalog(), panda(), config("ode", "oracle-nbv"), {}), NotFoundError);
  EXPECT_THROW(run_trial(scene("simple_three"), catalog(), panda(), config("bullet", "initial"), {}), NotFoundError);
  Config c = config("ode", "initial");
  c.grasp.detector = "vgn";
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
}  // namespace nbvgrasp::sim
