// Grasp data (the learned quality's labels): the pregrasp-start execution on hand-built scenes, on
// both engines, and the generator's determinism, resume and spec errors.

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "nbvgrasp/backends/register_backends.hpp"
#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/experiment/grasp_data.hpp"
#include "nbvgrasp/grasp/grasp_features.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "physics_test_util.hpp"

namespace nbvgrasp {
namespace {

namespace fs = std::filesystem;
using sim::GraspOutcomeType;

grasp::Grasp top_grasp(const Eigen::Vector3d& p, const Eigen::Vector3d& closing, double width) {
  grasp::Grasp g;
  g.pose = grasp::grasp_pose(p, Eigen::Vector3d(0, 0, -1), closing);
  g.width = width;
  return g;
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class GraspLabelTest : public ::testing::TestWithParam<std::string> {
 protected:
  static void SetUpTestSuite() {
    backends::register_builtin_backends();
    catalog_ = new ObjectCatalog(test::physics_catalog());
    model_ = new robot::PandaModel(
        robot::load_robot_description(test::data_dir() + "/robots/panda.yaml"));
  }
  static void TearDownTestSuite() {
    delete catalog_;
    delete model_;
  }
  sim::GraspOutcome label(const sim::Scene& scene, const grasp::Grasp& g, int object) const {
    return experiment::execute_grasp_from_pregrasp(scene, *catalog_, *model_, Config(), GetParam(),
                                                   g, object);
  }
  static ObjectCatalog* catalog_;
  static robot::PandaModel* model_;
};
ObjectCatalog* GraspLabelTest::catalog_ = nullptr;
robot::PandaModel* GraspLabelTest::model_ = nullptr;

TEST_P(GraspLabelTest, TopGraspAcrossABoxHoldsIt) {
  // A 5 cm cube of 0.1 kg on the table; pads 1.5 cm below its top.
  const sim::Scene scene = test::one_object_scene("box5_light", test::make_pose({0.5, 0.0, 0.025}));
  const auto out = label(scene, top_grasp({0.5, 0.0, 0.035}, {0, 1, 0}, 0.05), 0);
  EXPECT_EQ(out.type, GraspOutcomeType::kSuccess) << out.message;
}

TEST_P(GraspLabelTest, GraspIntoTheTableFails) {
  // The TCP 5 mm above the table: the finger tips (1 cm beyond the TCP) reach into it.
  const sim::Scene scene = test::one_object_scene("box5_light", test::make_pose({0.5, 0.0, 0.025}));
  const auto out = label(scene, top_grasp({0.5, 0.0, 0.005}, {0, 1, 0}, 0.05), 0);
  EXPECT_NE(out.type, GraspOutcomeType::kSuccess) << out.message;
  EXPECT_EQ(out.type, GraspOutcomeType::kCollision) << out.message;
}

TEST_P(GraspLabelTest, GraspWhoseFingerLandsOnANeighbourFails) {
  // A second cube 1 cm beside the target along the closing line: the open finger (opening 7 cm)
  // comes down on it.
  sim::Scene scene = test::one_object_scene("box5_light", test::make_pose({0.5, 0.0, 0.025}));
  scene.objects.push_back({"box5", test::make_pose({0.5, 0.06, 0.025})});
  const auto out = label(scene, top_grasp({0.5, 0.0, 0.035}, {0, 1, 0}, 0.05), 0);
  EXPECT_EQ(out.type, GraspOutcomeType::kCollision) << out.message;
}

INSTANTIATE_TEST_SUITE_P(Engines, GraspLabelTest,
                         ::testing::Values(std::string("ode"), std::string("simbody")),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

class GraspDataGeneratorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    backends::register_builtin_backends();
    catalog_ = new ObjectCatalog(ObjectCatalog::load(test::data_dir() + "/objects/catalog.json"));
    model_ = new robot::PandaModel(
        robot::load_robot_description(test::data_dir() + "/robots/panda.yaml"));
  }
  static void TearDownTestSuite() {
    delete catalog_;
    delete model_;
    for (const std::string& d : dirs_) fs::remove_all(d);
  }
  static experiment::GraspDataSpec small_spec() {
    return experiment::parse_grasp_data_spec(
        "name: t\nkinds: [packed]\nfirst_seed: 4100\nscenes: 2\nviews: {min: 2, max: 3}\n"
        "grasps_per_scene: 3\n",
        "test spec", test::data_dir());
  }
  static std::string out_dir(const std::string& name) {
    // Per process: test runs of other checkouts on the same machine use the same names.
    const fs::path p = fs::temp_directory_path() /
                       ("nbvgrasp_grasp_data_" + std::to_string(::getpid()) + "_" + name);
    fs::remove_all(p);
    dirs_.push_back(p.string());
    return p.string();
  }
  static ObjectCatalog* catalog_;
  static robot::PandaModel* model_;
  static std::vector<std::string> dirs_;
};
std::vector<std::string> GraspDataGeneratorTest::dirs_;
ObjectCatalog* GraspDataGeneratorTest::catalog_ = nullptr;
robot::PandaModel* GraspDataGeneratorTest::model_ = nullptr;

TEST_F(GraspDataGeneratorTest, SameSpecGivesTheSameBytesAcrossJobsAndResume) {
  experiment::GraspDataOptions a;
  a.out_dir = out_dir("a");
  const auto sa = experiment::generate_grasp_data(small_spec(), *catalog_, *model_, a);
  EXPECT_EQ(sa.scenes_done, 2u);
  EXPECT_EQ(sa.labels, 6u);
  // Two workers, and a run that stops after one scene and is resumed.
  experiment::GraspDataOptions b;
  b.out_dir = out_dir("b");
  b.jobs = 2;
  b.limit = 1;
  experiment::generate_grasp_data(small_spec(), *catalog_, *model_, b);
  b.limit.reset();
  const auto sb = experiment::generate_grasp_data(small_spec(), *catalog_, *model_, b);
  EXPECT_EQ(sb.scenes_skipped, 1u);
  EXPECT_EQ(slurp(sa.output), slurp(sb.output));
  // Every line carries what the issue asks of a label.
  std::ifstream in(sa.output);
  std::string line;
  while (std::getline(in, line)) {
    const auto j = nlohmann::json::parse(line);
    EXPECT_EQ(j.at("features").size(), static_cast<std::size_t>(grasp::kGraspFeatureCount));
    for (const char* key : {"scene", "scene_seed", "views", "grasp", "engine", "outcome", "label",
                            "analytic_quality"})
      EXPECT_TRUE(j.contains(key)) << key;
  }
  const auto manifest = nlohmann::json::parse(slurp(a.out_dir + "/dataset.json"));
  EXPECT_EQ(manifest.at("feature_names"), nlohmann::json(grasp::grasp_feature_names()));
}

TEST_F(GraspDataGeneratorTest, TornLastLineIsRemovedAndItsSceneRelabelled) {
  experiment::GraspDataOptions o;
  o.out_dir = out_dir("torn");
  const auto s1 = experiment::generate_grasp_data(small_spec(), *catalog_, *model_, o);
  const std::string full = slurp(s1.output);
  {
    std::ofstream out(s1.output, std::ios::trunc | std::ios::binary);
    out << full.substr(0, full.size() - 20);  // the second scene's last line cut
  }
  const auto s2 = experiment::generate_grasp_data(small_spec(), *catalog_, *model_, o);
  // The second scene's block was incomplete: cut off and labelled again, to the same bytes.
  EXPECT_EQ(s2.scenes_skipped, 1u);
  EXPECT_EQ(s2.scenes_done, 1u);
  EXPECT_EQ(slurp(s1.output), full);
}

TEST_F(GraspDataGeneratorTest, ModelSelectionLabelsGraspsTheModelScoresAboveItsThreshold) {
  // The shipped model as the selector: every line says so and carries its score; the packed scene
  // has candidates above 0.7, so the first ones labelled reach it.
  const fs::path spec_path = fs::path(out_dir("spec")) / "chosen.yaml";
  fs::create_directories(spec_path.parent_path());
  std::ofstream(spec_path) << "name: c\nkinds: [packed]\nfirst_seed: 4100\nscenes: 1\n"
                              "views: {min: 3, max: 3}\ngrasps_per_scene: 3\n"
                              "selection: {model: "
                           << test::data_dir() << "/models/grasp_quality_ode.json}\n";
  const experiment::GraspDataSpec spec =
      experiment::load_grasp_data_spec(spec_path.string(), test::data_dir());
  experiment::GraspDataOptions o;
  o.out_dir = out_dir("chosen");
  const auto summary = experiment::generate_grasp_data(spec, *catalog_, *model_, o);
  EXPECT_EQ(summary.labels, 3u);
  std::ifstream in(summary.output);
  std::string line;
  int above = 0;
  while (std::getline(in, line)) {
    const auto j = nlohmann::json::parse(line);
    EXPECT_EQ(j.at("selection"), "model");
    const double q = j.at("selection_quality").get<double>();
    EXPECT_TRUE(q >= 0.0 && q <= 1.0) << q;
    above += q >= 0.7 ? 1 : 0;
  }
  EXPECT_EQ(above, 3);
}

// The small spec's dataset, generated once for the featurize tests.
class GraspFeaturizeTest : public GraspDataGeneratorTest {
 protected:
  static const std::string& generated() {
    static const std::string dir = [] {
      experiment::GraspDataOptions o;
      o.out_dir = out_dir("featurize_source");
      experiment::generate_grasp_data(small_spec(), *catalog_, *model_, o);
      return o.out_dir;
    }();
    return dir;
  }
  // A copy of the generated dataset, each line and the manifest passed through `edit`.
  static std::string edited_copy(const std::string& name,
                                 const std::function<void(nlohmann::json*)>& edit_line,
                                 const std::function<void(nlohmann::json*)>& edit_manifest) {
    const std::string dir = out_dir(name);
    fs::create_directories(dir);
    fs::copy(generated() + "/scenes", dir + "/scenes");
    auto manifest = nlohmann::json::parse(slurp(generated() + "/dataset.json"));
    edit_manifest(&manifest);
    std::ofstream(dir + "/dataset.json") << manifest.dump(2) << "\n";
    std::ifstream in(generated() + "/t-ode.jsonl");
    std::ofstream out(dir + "/t-ode.jsonl", std::ios::binary);
    std::string line;
    while (std::getline(in, line)) {
      auto j = nlohmann::json::parse(line);
      edit_line(&j);
      out << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
    }
    return dir;
  }
};

TEST_F(GraspFeaturizeTest, ThisBuildsDataComesBackByteForByte) {
  const std::string out = out_dir("featurize_same");
  const auto s = experiment::featurize_grasp_data(small_spec(), *catalog_, generated(), out);
  EXPECT_EQ(s.labels, 6u);
  EXPECT_EQ(s.scenes, 2u);
  EXPECT_EQ(slurp(out + "/t-ode.jsonl"), slurp(generated() + "/t-ode.jsonl"));
  EXPECT_EQ(slurp(out + "/dataset.json"), slurp(generated() + "/dataset.json"));
  EXPECT_TRUE(fs::exists(out + "/scenes/packed-4100.json"));
}

// Data of an older build that computed fewer features (here: without the last five) gets them
// without executing a grasp: the result is what this build's generator writes.
TEST_F(GraspFeaturizeTest, OlderDataGainsTheNewFeatures) {
  const auto drop_last = [](nlohmann::json* array) {
    for (int k = 0; k < 5; ++k) array->erase(array->size() - 1);
  };
  const std::string old = edited_copy(
      "featurize_old", [&](nlohmann::json* j) { drop_last(&j->at("features")); },
      [&](nlohmann::json* m) { drop_last(&m->at("feature_names")); });
  const std::string out = out_dir("featurize_new");
  experiment::featurize_grasp_data(small_spec(), *catalog_, old, out);
  EXPECT_EQ(slurp(out + "/t-ode.jsonl"), slurp(generated() + "/t-ode.jsonl"));
  EXPECT_EQ(slurp(out + "/dataset.json"), slurp(generated() + "/dataset.json"));
}

TEST_F(GraspFeaturizeTest, AFeatureOfAnotherMapIsRefusedWithFileAndLine) {
  bool first = true;
  const std::string other = edited_copy(
      "featurize_other",
      [&](nlohmann::json* j) {
        if (first) j->at("features")[0] = j->at("features")[0].get<double>() + 0.001;
        first = false;
      },
      [](nlohmann::json*) {});
  try {
    experiment::featurize_grasp_data(small_spec(), *catalog_, other, out_dir("featurize_x"));
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("t-ode.jsonl:1"), std::string::npos) << what;
    EXPECT_NE(what.find("'width'"), std::string::npos) << what;
  }
}

TEST_F(GraspFeaturizeTest, ViewsOfAnotherSpecAreRefused) {
  const experiment::GraspDataSpec other = experiment::parse_grasp_data_spec(
      "name: t\nkinds: [packed]\nfirst_seed: 4100\nscenes: 2\nviews: {min: 4, max: 4}\n"
      "grasps_per_scene: 3\n",
      "other spec", test::data_dir());
  try {
    experiment::featurize_grasp_data(other, *catalog_, generated(), out_dir("featurize_v"));
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("views"), std::string::npos) << e.what();
  }
}

TEST_F(GraspFeaturizeTest, MissingSceneFileAndExistingOutputAreNamed) {
  const std::string no_scene = edited_copy(
      "featurize_noscene", [](nlohmann::json*) {}, [](nlohmann::json*) {});
  fs::remove(no_scene + "/scenes/packed-4100.json");
  try {
    experiment::featurize_grasp_data(small_spec(), *catalog_, no_scene, out_dir("featurize_n"));
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("packed-4100.json"), std::string::npos) << e.what();
  }
  EXPECT_THROW(experiment::featurize_grasp_data(small_spec(), *catalog_, generated(), no_scene),
               InputError);  // it holds a dataset.json
}

std::vector<nlohmann::json> label_lines(const std::string& path) {
  std::vector<nlohmann::json> out;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) out.push_back(nlohmann::json::parse(line));
  return out;
}

// An experiment folder as views_from reads it: scenes/ and one record per trial with the views.
std::string write_trial_records(const std::string& dir, const std::string& scene_file,
                                const std::vector<std::pair<std::string, std::uint64_t>>& trials,
                                const std::vector<Pose>& views,
                                const std::string& target = "025_mug") {
  fs::create_directories(dir + "/scenes");
  std::ofstream out(dir + "/t.jsonl");
  for (const auto& [scene, seed] : trials) {
    fs::copy_file(scene_file, dir + "/scenes/" + scene + ".json",
                  fs::copy_options::overwrite_existing);
    nlohmann::json r = {{"scene", scene}, {"seed", seed}, {"target", {{"id", target}}}};
    for (const Pose& T : views) {
      const Eigen::Vector4d q = quat_xyzw(T);
      r["view_records"].push_back(
          {{"camera_true",
            {{"position", {T.translation().x(), T.translation().y(), T.translation().z()}},
             {"quaternion", {q[0], q[1], q[2], q[3]}}}}});
    }
    out << r.dump() << "\n";
  }
  return dir;
}

std::vector<Pose> two_views() {
  const Config c;
  return {hemisphere_view(c.workspace.center(), c.planner.hemisphere_radius, 0.3, 1.2),
          hemisphere_view(c.workspace.center(), c.planner.hemisphere_radius, 2.5, 0.9)};
}

TEST_F(GraspFeaturizeTest, ViewsFromLabelsEachTrialsSceneOnItsViews) {
  const std::string trials =
      write_trial_records(out_dir("trials"), generated() + "/scenes/packed-4100.json",
                          {{"packed-7000", 7000}}, two_views());
  const experiment::GraspDataSpec spec = experiment::parse_grasp_data_spec(
      "name: v\nviews_from: " + trials + "\ngrasps_per_scene: 2\n", "views spec", test::data_dir());
  ASSERT_EQ(spec.scene_count, 1);
  experiment::GraspDataOptions o;
  o.out_dir = out_dir("views_from");
  const auto summary = experiment::generate_grasp_data(spec, *catalog_, *model_, o);
  EXPECT_EQ(summary.labels, 2u);
  for (const nlohmann::json& j : label_lines(summary.output)) {
    EXPECT_EQ(j.at("scene"), "packed-7000");
    EXPECT_EQ(j.at("scene_seed"), 7000);
    EXPECT_EQ(j.at("kind"), "packed");
    EXPECT_EQ(j.at("trial_target"), "025_mug");
    ASSERT_EQ(j.at("views").size(), 2u);
    const auto& v = j.at("views")[1];
    EXPECT_NEAR(v[0].get<double>(), two_views()[1].translation().x(), 1e-12);
    EXPECT_NEAR(v[2].get<double>(), two_views()[1].translation().z(), 1e-12);
  }
  // The trial's scene file is kept beside the labels, and the features come back the same.
  EXPECT_EQ(slurp(o.out_dir + "/scenes/packed-7000.json"),
            slurp(generated() + "/scenes/packed-4100.json"));
  const std::string again = out_dir("views_from_featurized");
  experiment::featurize_grasp_data(spec, *catalog_, o.out_dir, again);
  EXPECT_EQ(slurp(again + "/v-ode.jsonl"), slurp(summary.output));
}

TEST_F(GraspFeaturizeTest, TargetOnlyLabelsTheGraspsMeantForTheTrialsTarget) {
  const std::string scene = generated() + "/scenes/packed-4100.json";
  const auto objects = nlohmann::json::parse(slurp(scene)).at("objects");
  ASSERT_GE(objects.size(), 2u);
  const std::string target = objects[1].at("id").get<std::string>();
  const std::string trials = write_trial_records(out_dir("trials_target"), scene,
                                                 {{"packed-7003", 7003}}, two_views(), target);
  const experiment::GraspDataSpec spec = experiment::parse_grasp_data_spec(
      "name: v\nviews_from: " + trials + "\ntarget_only: true\ngrasps_per_scene: 3\n",
      "target spec", test::data_dir());
  experiment::GraspDataOptions o;
  o.out_dir = out_dir("target_only");
  const auto summary = experiment::generate_grasp_data(spec, *catalog_, *model_, o);
  ASSERT_GT(summary.labels, 0u);
  for (const nlohmann::json& j : label_lines(summary.output)) {
    EXPECT_EQ(j.at("object"), target);
    EXPECT_EQ(j.at("trial_target"), target);
  }
  EXPECT_THROW(experiment::parse_grasp_data_spec("name: v\ntarget_only: true\n", "no views",
                                                 test::data_dir()),
               ConfigError);
}

TEST_F(GraspFeaturizeTest, ViewsFromRefusesGeneratorFieldsEvaluationSeedsAndRepeats) {
  const std::string scene = generated() + "/scenes/packed-4100.json";
  const auto parse = [](const std::string& yaml) {
    return experiment::parse_grasp_data_spec(yaml, "views spec", test::data_dir());
  };
  const std::string ok =
      write_trial_records(out_dir("trials_ok"), scene, {{"pile-7001", 7001}}, two_views());
  EXPECT_THROW(parse("name: v\nviews_from: " + ok + "\nscenes: 3\n"), ConfigError);
  EXPECT_THROW(parse("name: v\nviews_from: /nonexistent/trials\n"), ConfigError);
  const std::string eval =
      write_trial_records(out_dir("trials_eval"), scene, {{"pile-1050", 1050}}, two_views());
  try {
    parse("name: v\nviews_from: " + eval + "\n");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("1000-1099"), std::string::npos) << e.what();
  }
  const std::string twice = write_trial_records(
      out_dir("trials_twice"), scene, {{"pile-7002", 7002}, {"pile-7002", 7002}}, two_views());
  try {
    parse("name: v\nviews_from: " + twice + "\n");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("twice"), std::string::npos) << e.what();
  }
}

TEST(ChooseGraspsPerObject, EachObjectsBestComesFirst) {
  // Object 0: candidates 0 (0.9) and 1 (0.95); object 1: 2 (0.8) and 4 (0.75); 3 is below 0.7.
  const std::vector<double> q = {0.9, 0.95, 0.8, 0.5, 0.75};
  const std::vector<int> object_of = {0, 0, 1, -1, 1};
  Rng rng(7);
  std::vector<std::size_t> two =
      experiment::choose_grasps_per_object(q, object_of, 0.7, 2, 2, &rng);
  EXPECT_EQ(two, (std::vector<std::size_t>{1, 2}));
}

TEST(ChooseGraspsPerObject, CandidatesBelowTheThresholdComeLast) {
  const std::vector<double> q = {0.9, 0.95, 0.8, 0.5, 0.75};
  const std::vector<int> object_of = {0, 0, 1, -1, 1};
  Rng rng(7);
  const auto all = experiment::choose_grasps_per_object(q, object_of, 0.7, 2, 10, &rng);
  ASSERT_EQ(all.size(), 5u);
  EXPECT_EQ(all.back(), 3u);
  std::vector<std::size_t> sorted = all;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(sorted, (std::vector<std::size_t>{0, 1, 2, 3, 4}));
}

TEST(ChooseGraspsPerObject, SameSeedSameChoice) {
  std::vector<double> q;
  std::vector<int> object_of;
  for (int i = 0; i < 200; ++i) {
    q.push_back(0.5 + 0.0025 * ((i * 37) % 200));
    object_of.push_back(i % 5);
  }
  Rng a(11), b(11), c(12);
  const auto ca = experiment::choose_grasps_per_object(q, object_of, 0.7, 5, 24, &a);
  EXPECT_EQ(ca, experiment::choose_grasps_per_object(q, object_of, 0.7, 5, 24, &b));
  EXPECT_NE(ca, experiment::choose_grasps_per_object(q, object_of, 0.7, 5, 24, &c));
  for (std::size_t i : ca) EXPECT_GE(q[i], 0.7);  // 24 of the 120 above the threshold
}

TEST(ChooseGraspsPerObject, ObjectOutOfRangeIsAnError) {
  Rng rng(1);
  EXPECT_THROW(experiment::choose_grasps_per_object({0.9}, {3}, 0.7, 2, 1, &rng), InputError);
  EXPECT_THROW(experiment::choose_grasps_per_object({0.9, 0.8}, {0}, 0.7, 2, 1, &rng), InputError);
}

TEST(GraspDataSpec, SelectionNeedsAModelAndAProbability) {
  for (const char* bad :
       {"selection: {min_quality: 0.7}\n", "selection: {model: m.json, min_quality: 1.5}\n",
        "selection: {model: m.json, quality: 0.7}\n"}) {
    EXPECT_THROW(experiment::parse_grasp_data_spec(bad, "s.yaml", test::data_dir()), ConfigError)
        << bad;
  }
  const auto s = experiment::parse_grasp_data_spec("selection: {model: ../m/q.json}\n",
                                                   "/a/b/s.yaml", test::data_dir());
  EXPECT_EQ(s.selection_model, "/a/m/q.json");  // relative to the spec's folder
  EXPECT_DOUBLE_EQ(s.selection_min_quality, 0.7);
}

TEST_F(GraspDataGeneratorTest, MissingSelectionModelNamesTheFile) {
  const auto spec = experiment::parse_grasp_data_spec(
      "kinds: [packed]\nfirst_seed: 4100\nscenes: 1\ngrasps_per_scene: 1\n"
      "selection: {model: no_such_model.json}\n",
      "/tmp/s.yaml", test::data_dir());
  experiment::GraspDataOptions o;
  o.out_dir = out_dir("nomodel");
  try {
    experiment::generate_grasp_data(spec, *catalog_, *model_, o);
    FAIL() << "no error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_model.json"), std::string::npos) << e.what();
  }
}

TEST(GraspDataSpec, EvaluationSeedsAreRefused) {
  try {
    experiment::parse_grasp_data_spec("first_seed: 990\nscenes: 20\n", "s.yaml", test::data_dir());
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("1000-1099"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("s.yaml"), std::string::npos) << e.what();
  }
}

TEST(GraspDataSpec, UnknownFieldAndBadKindNameTheField) {
  EXPECT_THROW(experiment::parse_grasp_data_spec("scnes: 3\n", "s.yaml", test::data_dir()),
               ConfigError);
  try {
    experiment::parse_grasp_data_spec("kinds: [heap]\n", "s.yaml", test::data_dir());
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("heap"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace nbvgrasp
