// The learned grasp quality (docs/GRASPING.md, "Learned grasp quality"): grasp datasets, the
// XGBoost model, its metrics and `nbvgrasp grasp-model train|eval`. Fixtures are written by the
// tests in the dataset format (dataset.json + *.jsonl shards).

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_runner.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/grasp/grasp_dataset.hpp"
#include "nbvgrasp/grasp/grasp_quality_metrics.hpp"
#include "nbvgrasp/grasp/grasp_quality_model.hpp"
#include "nbvgrasp/grasp/label_agreement.hpp"

namespace nbvgrasp::grasp {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

fs::path process_dir() {
  return fs::temp_directory_path() / ("nbvgrasp_gqm_test_" + std::to_string(getpid()));
}

// Removes this process's directories after each test.
class RemoveTestDirs : public ::testing::EmptyTestEventListener {
  void OnTestEnd(const ::testing::TestInfo&) override {
    std::error_code ec;
    fs::remove_all(process_dir(), ec);
  }
};
const bool kRemoveTestDirsRegistered = [] {
  ::testing::UnitTest::GetInstance()->listeners().Append(new RemoveTestDirs);
  return true;
}();

// A fresh directory per test (ctest runs tests in parallel processes).
fs::path test_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = process_dir() / (std::string(info->test_suite_name()) + "_" + info->name());
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

void write_text(const fs::path& p, const std::string& s) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << s;
}

std::vector<std::string> feature_names(int n) {
  std::vector<std::string> names;
  for (int k = 0; k < n; ++k) names.push_back("f" + std::to_string(k));
  return names;
}

void write_dataset_json(const fs::path& dir, int num_features) {
  fs::create_directories(dir);
  Json meta = {{"format", "nbvgrasp-grasp-data"},
               {"version", 1},
               {"feature_names", feature_names(num_features)},
               {"generator", "grasp_quality_model_test"}};
  write_text(dir / "dataset.json", meta.dump(2));
}

Json row(const std::string& scene, const std::string& engine, int candidate, int label,
         const std::vector<double>& features, double analytic) {
  Json f = Json::array();
  for (double v : features) f.push_back(std::isnan(v) ? Json(nullptr) : Json(v));
  return {{"scene", scene},
          {"scene_seed", 2001},
          {"kind", "packed"},
          {"engine", engine},
          {"candidate", candidate},
          {"grasp", {{"pose", {0.5, 0.0, 0.05, 0, 0, 0, 1}}, {"width", 0.05}}},
          {"outcome", label ? "success" : "slipped"},
          {"label", label},
          {"features", f},
          {"analytic_quality", analytic}};
}

// Separable synthetic data: label = [f0 + 0.5 f1 > 0.1]; f2..f5 noise; f5 missing in 1 of 10 rows.
// The analytic quality is a noisy version of the same rule. Scenes first_scene.. are split over
// two shards (a blank line in between).
void write_synthetic(const fs::path& dir, int first_scene, int scenes, int per_scene,
                     std::uint32_t seed, const std::string& engine = "ode") {
  constexpr int kFeatures = 6;
  write_dataset_json(dir, kFeatures);
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01;
  std::ofstream a(dir / "part-000.jsonl"), b(dir / "part-001.jsonl");
  for (int s = first_scene; s < first_scene + scenes; ++s) {
    std::ofstream& out = s % 2 ? b : a;
    for (int c = 0; c < per_scene; ++c) {
      std::vector<double> f(kFeatures);
      for (double& v : f) v = n01(rng);
      const int label = f[0] + 0.5 * f[1] > 0.1 ? 1 : 0;
      if (c % 10 == 3) f[5] = std::numeric_limits<double>::quiet_NaN();
      const double analytic =
          std::clamp(0.5 + 0.2 * (f[0] + 0.5 * f[1]) + 0.3 * n01(rng), 0.0, 1.0);
      out << row("packed-" + std::to_string(s), engine, c, label, f, analytic).dump() << "\n";
    }
    out << "\n";
  }
}

TrainOptions quick_options(std::uint64_t seed = 7) {
  TrainOptions o;
  o.rounds = 60;
  o.max_depth = 4;
  o.seed = seed;
  return o;
}

// ---- metrics on hand-computed cases ----

TEST(GraspQualityMetrics, AucPerfectReversedTiedAndAveragedTies) {
  const std::vector<int> labels = {0, 0, 1, 1};
  EXPECT_DOUBLE_EQ(roc_auc({0.1, 0.2, 0.8, 0.9}, labels), 1.0);
  EXPECT_DOUBLE_EQ(roc_auc({0.9, 0.8, 0.2, 0.1}, labels), 0.0);
  EXPECT_DOUBLE_EQ(roc_auc({0.5, 0.5, 0.5, 0.5}, labels), 0.5);
  // Positives 0.5, 0.9 against negatives 0.1, 0.5: 1 + 0.5 + 1 + 1 = 3.5 of 4 pairs.
  EXPECT_DOUBLE_EQ(roc_auc({0.1, 0.5, 0.5, 0.9}, {0, 0, 1, 1}), 0.875);
  // Same with unsorted input order.
  EXPECT_DOUBLE_EQ(roc_auc({0.5, 0.9, 0.1, 0.5}, {1, 1, 0, 0}), 0.875);
  EXPECT_TRUE(std::isnan(roc_auc({0.1, 0.2}, {1, 1})));
  EXPECT_THROW(roc_auc({0.1}, {0, 1}), InputError);
}

TEST(GraspQualityMetrics, BrierScore) {
  EXPECT_DOUBLE_EQ(brier_score({1.0, 0.0}, {1, 0}), 0.0);
  EXPECT_DOUBLE_EQ(brier_score({1.0, 0.0, 0.5}, {1, 1, 0}), (0.0 + 1.0 + 0.25) / 3.0);
  EXPECT_TRUE(std::isnan(brier_score({}, {})));
}

TEST(GraspQualityMetrics, BestGraspPrecisionPerSceneWithCandidateTieBreak) {
  // Scene A: the top score is a failure. Scene B: two rows tie; candidate 2 (a success) comes
  // before candidate 5 (a failure) although it is the later row. Scene C: one failure.
  const std::vector<double> scores = {0.9, 0.3, 0.2, 0.2, 0.7};
  const std::vector<int> labels = {0, 1, 0, 1, 0};
  const std::vector<std::string> groups = {"A", "A", "B", "B", "C"};
  const std::vector<int> candidates = {0, 1, 5, 2, 0};
  const BestGraspPrecision p = best_grasp_precision(scores, labels, groups, candidates);
  EXPECT_EQ(p.groups, 3u);
  EXPECT_EQ(p.hits, 1u);
  EXPECT_DOUBLE_EQ(p.precision, 1.0 / 3.0);
  EXPECT_TRUE(std::isnan(best_grasp_precision({}, {}, {}, {}).precision));
}

TEST(GraspQualityMetrics, ReliabilityBins) {
  const std::vector<ReliabilityBin> bins =
      reliability_diagram({0.05, 0.15, 0.12, 1.0, 0.95, -0.2}, {0, 1, 0, 1, 0, 0}, 10);
  ASSERT_EQ(bins.size(), 10u);
  EXPECT_EQ(bins[0].count, 2u);  // 0.05 and -0.2 clamped to 0
  EXPECT_DOUBLE_EQ(bins[0].mean_predicted, 0.025);
  EXPECT_DOUBLE_EQ(bins[0].observed_frequency, 0.0);
  EXPECT_EQ(bins[1].count, 2u);
  EXPECT_DOUBLE_EQ(bins[1].mean_predicted, 0.135);
  EXPECT_DOUBLE_EQ(bins[1].observed_frequency, 0.5);
  EXPECT_EQ(bins[9].count, 2u);  // 1.0 falls in the last bin
  EXPECT_DOUBLE_EQ(bins[9].observed_frequency, 0.5);
  EXPECT_EQ(bins[5].count, 0u);
  EXPECT_TRUE(std::isnan(bins[5].mean_predicted));
  EXPECT_DOUBLE_EQ(bins[3].lower, 0.3);
  EXPECT_DOUBLE_EQ(bins[3].upper, 0.4);
}

TEST(GraspQualityMetrics, EvaluateScorerGroupsByEngineAndScene) {
  GraspDataset d;
  d.feature_names = {"f0"};
  d.features = {0, 0, 0, 0};
  d.labels = {1, 0, 0, 1};
  d.groups = {"s1", "s1", "s1", "s1"};
  d.engines = {"ode", "ode", "simbody", "simbody"};
  d.candidates = {0, 1, 0, 1};
  d.analytic_quality = {0.9, 0.1, 0.9, 0.1};
  d.outcomes = {"success", "slipped", "slipped", "success"};
  const ScorerMetrics m = evaluate_scorer("analytic", d.analytic_quality, d);
  EXPECT_EQ(m.rows, 4u);
  EXPECT_EQ(m.positives, 2u);
  EXPECT_EQ(m.best_grasp.groups, 2u);  // ode/s1 and simbody/s1
  EXPECT_EQ(m.best_grasp.hits, 1u);
  EXPECT_DOUBLE_EQ(m.auc, 0.5);
  EXPECT_EQ(m.reliability.size(), 10u);
  EXPECT_THROW(evaluate_scorer("x", {0.5}, d), InputError);
}

// ---- datasets ----

TEST(GraspDataset, LoadsShardsInOrderWithNullAsNaN) {
  const fs::path dir = test_dir() / "data";
  write_dataset_json(dir, 2);
  write_text(dir / "b.jsonl", row("s2", "simbody", 0, 0, {3.0, 4.0}, 0.0).dump() + "\n");
  write_text(dir / "a.jsonl", row("s1", "ode", 4, 1, {1.0, std::nan("")}, 0.75).dump() + "\n\n" +
                                  row("s1", "ode", 5, 0, {2.0, 2.5}, 0.5).dump());  // no final \n
  write_text(dir / "notes.txt", "ignored");
  const GraspDataset d = load_grasp_dataset(dir.string());
  ASSERT_EQ(d.rows(), 3u);
  EXPECT_EQ(d.feature_names, (std::vector<std::string>{"f0", "f1"}));
  EXPECT_EQ(d.groups, (std::vector<std::string>{"s1", "s1", "s2"}));
  EXPECT_EQ(d.engines, (std::vector<std::string>{"ode", "ode", "simbody"}));
  EXPECT_EQ(d.candidates, (std::vector<int>{4, 5, 0}));
  EXPECT_EQ(d.labels, (std::vector<int>{1, 0, 0}));
  EXPECT_EQ(d.outcomes[0], "success");
  EXPECT_DOUBLE_EQ(d.analytic_quality[0], 0.75);
  ASSERT_EQ(d.features.size(), 6u);
  EXPECT_FLOAT_EQ(d.features[0], 1.0f);
  EXPECT_TRUE(std::isnan(d.features[1]));
  EXPECT_FLOAT_EQ(d.features[5], 4.0f);
  EXPECT_EQ(d.positives(), 1u);

  const GraspDataset ode = filter_by_engine(d, "ode");
  EXPECT_EQ(ode.rows(), 2u);
  EXPECT_EQ(ode.features.size(), 4u);
  EXPECT_EQ(filter_by_engine(d, "").rows(), 3u);
  EXPECT_EQ(load_grasp_datasets({dir.string(), dir.string()}).rows(), 6u);
}

// The InputError of loading `dir` names `expected_in_message` (file, line, field).
void expect_dataset_error(const fs::path& dir, const std::vector<std::string>& expected) {
  try {
    load_grasp_dataset(dir.string());
    FAIL() << "no InputError for " << dir;
  } catch (const InputError& e) {
    for (const std::string& s : expected)
      EXPECT_NE(std::string(e.what()).find(s), std::string::npos)
          << "message '" << e.what() << "' lacks '" << s << "'";
  }
}

TEST(GraspDataset, ErrorsNameFileLineAndField) {
  const fs::path root = test_dir();
  const std::string good = row("s1", "ode", 0, 1, {1.0, 2.0}, 0.5).dump();

  expect_dataset_error(root / "absent", {"absent"});
  fs::create_directories(root / "no_meta");
  write_text(root / "no_meta" / "a.jsonl", good + "\n");
  expect_dataset_error(root / "no_meta", {"no_meta/dataset.json", "missing"});

  write_dataset_json(root / "bad_format", 2);
  write_text(root / "bad_format" / "dataset.json",
             R"({"format": "something-else", "version": 1, "feature_names": ["f0", "f1"]})");
  expect_dataset_error(root / "bad_format", {"dataset.json", "format", "nbvgrasp-grasp-data"});

  write_dataset_json(root / "bad_version", 2);
  write_text(root / "bad_version" / "dataset.json",
             R"({"format": "nbvgrasp-grasp-data", "version": 2, "feature_names": ["f0", "f1"]})");
  expect_dataset_error(root / "bad_version", {"dataset.json", "version"});

  write_dataset_json(root / "no_shards", 2);
  expect_dataset_error(root / "no_shards", {"no_shards", ".jsonl"});

  write_dataset_json(root / "not_json", 2);
  write_text(root / "not_json" / "a.jsonl", good + "\n" + "this is not json\n");
  expect_dataset_error(root / "not_json", {"not_json/a.jsonl:2", "not valid JSON"});

  write_dataset_json(root / "truncated", 2);
  write_text(root / "truncated" / "a.jsonl", good + "\n" + good.substr(0, good.size() / 2));
  expect_dataset_error(root / "truncated", {"truncated/a.jsonl:2", "truncated"});

  write_dataset_json(root / "missing_field", 2);
  Json no_label = Json::parse(good);
  no_label.erase("label");
  write_text(root / "missing_field" / "a.jsonl", "\n" + good + "\n" + no_label.dump() + "\n");
  expect_dataset_error(root / "missing_field", {"missing_field/a.jsonl:3", "'label'"});

  write_dataset_json(root / "bad_label", 2);
  write_text(root / "bad_label" / "a.jsonl", row("s1", "ode", 0, 2, {1.0, 2.0}, 0.5).dump());
  expect_dataset_error(root / "bad_label", {"bad_label/a.jsonl:1", "'label'", "0 or 1"});

  write_dataset_json(root / "wrong_length", 2);
  write_text(root / "wrong_length" / "a.jsonl", row("s1", "ode", 0, 1, {1.0}, 0.5).dump());
  expect_dataset_error(root / "wrong_length",
                       {"wrong_length/a.jsonl:1", "'features'", "1 values", "expected 2"});

  write_dataset_json(root / "string_feature", 2);
  Json str = Json::parse(good);
  str["features"][1] = "x";
  write_text(root / "string_feature" / "a.jsonl", str.dump());
  expect_dataset_error(root / "string_feature", {"a.jsonl:1", "'f1'", "number or null"});

  write_dataset_json(root / "other_features", 3);
  write_text(root / "other_features" / "a.jsonl", row("s1", "ode", 0, 1, {1, 2, 3}, 0.5).dump());
  write_dataset_json(root / "two_features", 2);
  write_text(root / "two_features" / "a.jsonl", good);
  EXPECT_THROW(
      load_grasp_datasets({(root / "two_features").string(), (root / "other_features").string()}),
      InputError);
}

// ---- model ----

TEST(GraspQualityModel, SeparableDataTrainsToHighHeldOutAuc) {
  const fs::path dir = test_dir();
  write_synthetic(dir / "train", 0, 40, 25, 1);
  write_synthetic(dir / "test", 1000, 20, 25, 2);
  const GraspDataset train = load_grasp_dataset((dir / "train").string());
  const GraspDataset test = load_grasp_dataset((dir / "test").string());
  const GraspQualityModel model =
      train_grasp_quality_model(train, TrainOptions{}, (dir / "model.json").string());
  EXPECT_EQ(model.feature_names(), train.feature_names);
  const std::vector<double> p = model.predict_batch(test.features, test.rows());
  ASSERT_EQ(p.size(), test.rows());
  for (double v : p) {
    EXPECT_GE(v, 0.0);
    EXPECT_LE(v, 1.0);
  }
  const ScorerMetrics m = evaluate_scorer("model", p, test);
  const ScorerMetrics a = evaluate_scorer("analytic", test.analytic_quality, test);
  EXPECT_GT(m.auc, 0.95);
  EXPECT_GT(m.auc, a.auc);
  EXPECT_LT(m.brier, 0.1);
  EXPECT_GT(m.best_grasp.precision, 0.9);
}

TEST(GraspQualityModel, SameSeedGivesIdenticalModelBytes) {
  const fs::path dir = test_dir();
  write_synthetic(dir / "data", 0, 20, 20, 3);
  const GraspDataset d = load_grasp_dataset((dir / "data").string());
  train_grasp_quality_model(d, quick_options(11), (dir / "a.json").string());
  train_grasp_quality_model(d, quick_options(11), (dir / "b.json").string());
  train_grasp_quality_model(d, quick_options(12), (dir / "c.json").string());
  const std::string a = read_bytes(dir / "a.json");
  ASSERT_GT(a.size(), 1000u);
  EXPECT_TRUE(a == read_bytes(dir / "b.json")) << "same data + seed gave different model files";
  EXPECT_FALSE(a == read_bytes(dir / "c.json")) << "the seed has no effect";
}

TEST(GraspQualityModel, LoadedModelPredictsAsTrained) {
  const fs::path dir = test_dir();
  write_synthetic(dir / "data", 0, 20, 20, 4);
  const GraspDataset d = load_grasp_dataset((dir / "data").string());
  const std::string path = (dir / "model.json").string();
  const GraspQualityModel trained = train_grasp_quality_model(d, quick_options(), path);
  const std::vector<double> expected = trained.predict_batch(d.features, d.rows());

  const GraspQualityModel loaded = GraspQualityModel::load(path);
  EXPECT_EQ(loaded.feature_names(), d.feature_names);
  EXPECT_EQ(loaded.path(), path);
  const std::vector<double> got = loaded.predict_batch(d.features, d.rows());
  ASSERT_EQ(got.size(), expected.size());
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i], expected[i]) << "row " << i;

  // One row at a time (NaN = missing included), copies and moves predict the same.
  const std::size_t nf = d.num_features();
  for (std::size_t i : {std::size_t{0}, std::size_t{3}, d.rows() - 1}) {
    const std::vector<float> r(d.features.begin() + i * nf, d.features.begin() + (i + 1) * nf);
    EXPECT_EQ(loaded.predict(r), expected[i]);
  }
  GraspQualityModel copy = loaded;
  EXPECT_EQ(copy.predict_batch(d.features, d.rows()), expected);
  GraspQualityModel moved = std::move(copy);
  EXPECT_EQ(moved.predict_batch(d.features, d.rows()), expected);
  copy = moved;
  EXPECT_EQ(copy.predict_batch(d.features, d.rows()), expected);
  EXPECT_TRUE(loaded.predict_batch({}, 0).empty());
}

TEST(GraspQualityModel, FlatTreesMatchXGBoostPrediction) {
  const fs::path dir = test_dir();
  write_synthetic(dir / "data", 0, 30, 20, 12);
  GraspDataset d = load_grasp_dataset((dir / "data").string());
  // Missing values in every feature, values on split thresholds are covered by the data itself.
  for (std::size_t i = 0; i < d.features.size(); i += 7)
    d.features[i] = std::numeric_limits<float>::quiet_NaN();
  for (const TrainOptions& o : {quick_options(), TrainOptions{}}) {
    const GraspQualityModel m = train_grasp_quality_model(d, o, (dir / "model.json").string());
    const std::vector<double> fast = m.predict_batch(d.features, d.rows());
    const std::vector<double> reference = m.predict_batch_xgboost(d.features.data(), d.rows());
    ASSERT_EQ(fast.size(), reference.size());
    for (std::size_t i = 0; i < fast.size(); ++i) EXPECT_EQ(fast[i], reference[i]) << "row " << i;
    // All-missing rows take every default direction.
    const std::vector<float> missing(d.num_features(), std::numeric_limits<float>::quiet_NaN());
    EXPECT_EQ(m.predict(missing), m.predict_batch_xgboost(missing.data(), 1)[0]);
  }
}

TEST(GraspQualityModel, TrainRejectsBadInput) {
  const fs::path dir = test_dir();
  write_synthetic(dir / "data", 0, 4, 10, 5);
  const GraspDataset d = load_grasp_dataset((dir / "data").string());
  const std::string out = (dir / "m.json").string();
  TrainOptions o = quick_options();
  o.engine = "simbody";
  EXPECT_THROW(train_grasp_quality_model(d, o, out), InputError);  // no rows of that engine
  o = quick_options();
  o.rounds = 0;
  EXPECT_THROW(train_grasp_quality_model(d, o, out), InputError);
  GraspDataset one_class = d;
  std::fill(one_class.labels.begin(), one_class.labels.end(), 1);
  EXPECT_THROW(train_grasp_quality_model(one_class, quick_options(), out), InputError);
  EXPECT_THROW(train_grasp_quality_model(d, quick_options(), (dir / "no/such/dir/m.json").string()),
               InputError);
  o = quick_options();
  o.engine = "ode";
  EXPECT_NO_THROW(train_grasp_quality_model(d, o, out));
}

// The InputError of GraspQualityModel::load names the file.
void expect_load_error(const std::string& path, const std::string& also = "") {
  try {
    GraspQualityModel::load(path);
    FAIL() << "no InputError for " << path;
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(path), std::string::npos) << msg;
    if (!also.empty()) {
      EXPECT_NE(msg.find(also), std::string::npos) << msg;
    }
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "multi-line message: " << msg;
  }
}

TEST(GraspQualityModel, LoadErrorsNameTheFile) {
  const fs::path dir = test_dir();
  write_synthetic(dir / "data", 0, 10, 10, 6);
  const GraspDataset d = load_grasp_dataset((dir / "data").string());
  const std::string good = (dir / "model.json").string();
  const GraspQualityModel model = train_grasp_quality_model(d, quick_options(), good);
  const std::string bytes = read_bytes(good);

  expect_load_error((dir / "absent.json").string(), "cannot open");
  write_text(dir / "corrupt.json", "{\"learner\": [1, 2,,]}");
  expect_load_error((dir / "corrupt.json").string(), "not valid JSON");
  write_text(dir / "truncated.json", bytes.substr(0, bytes.size() / 2));
  expect_load_error((dir / "truncated.json").string(), "truncated");
  write_text(dir / "empty.json", "");
  expect_load_error((dir / "empty.json").string());

  Json j = Json::parse(bytes);
  j["learner"]["attributes"] = Json::object();
  write_text(dir / "plain_xgboost.json", j.dump());
  expect_load_error((dir / "plain_xgboost.json").string(), "nbvgrasp_format");
  j = Json::parse(bytes);
  j["learner"]["attributes"]["nbvgrasp_version"] = "99";
  write_text(dir / "future.json", j.dump());
  expect_load_error((dir / "future.json").string(), "nbvgrasp_version");
  j = Json::parse(bytes);
  j["learner"]["attributes"]["nbvgrasp_version"] = 1;
  write_text(dir / "numeric_version.json", j.dump());
  expect_load_error((dir / "numeric_version.json").string(), "attributes");
  j = Json::parse(bytes);
  j["learner"]["attributes"]["nbvgrasp_feature_names"] = "[\"only_one\"]";
  write_text(dir / "few_names.json", j.dump());
  expect_load_error((dir / "few_names.json").string(), "features");
  write_text(dir / "not_a_model.json", R"({"learner": {"attributes": {"nbvgrasp_format":
      "nbvgrasp-grasp-quality-model", "nbvgrasp_version": "1", "nbvgrasp_feature_names": "[\"a\"]"}}})");
  expect_load_error((dir / "not_a_model.json").string(), "XGBoost");

  // Wrong feature count at prediction time.
  try {
    model.predict(std::vector<float>(d.num_features() + 1, 0.0f));
    FAIL() << "no InputError for a wrong feature count";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(good), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(std::to_string(d.num_features())), std::string::npos);
  }
  EXPECT_THROW(model.predict_batch(std::vector<float>(5, 0.0f), 2), InputError);
}

// ---- CLI ----

TEST(GraspModelCli, TrainAndEvalEndToEnd) {
  const fs::path dir = test_dir();
  write_synthetic(dir / "train", 0, 16, 15, 7);
  write_synthetic(dir / "train_simbody", 100, 4, 15, 8, "simbody");
  write_synthetic(dir / "test", 500, 8, 15, 9);
  const std::string model = (dir / "model.json").string();
  const test::CommandResult train =
      test::run_cli("grasp-model train --data " + (dir / "train").string() + " --data " +
                    (dir / "train_simbody").string() + " --engine ode --out " + model +
                    " --seed 3 --rounds 40 --max-depth 4");
  ASSERT_EQ(train.exit_code, 0) << train.output;
  EXPECT_NE(train.output.find("240 rows"), std::string::npos) << train.output;
  ASSERT_TRUE(fs::exists(model));

  const fs::path report = dir / "report";
  const test::CommandResult eval =
      test::run_cli("grasp-model eval --model " + model + " --data " + (dir / "test").string() +
                    " --out " + report.string() + " --engine ode");
  ASSERT_EQ(eval.exit_code, 0) << eval.output;
  EXPECT_TRUE(fs::exists(report / "reliability.png"));
  EXPECT_GT(fs::file_size(report / "reliability.png"), 1000u);
  const std::string summary = read_bytes(report / "summary.md");
  EXPECT_NE(summary.find("| model | 120 |"), std::string::npos) << summary;
  EXPECT_NE(summary.find("| analytic | 120 |"), std::string::npos) << summary;
  const Json metrics = Json::parse(read_bytes(report / "metrics.json"));
  ASSERT_EQ(metrics["scorers"].size(), 2u);
  EXPECT_EQ(metrics["scorers"][0]["name"], "model");
  EXPECT_EQ(metrics["scorers"][1]["name"], "analytic");
  EXPECT_EQ(metrics["scorers"][0]["rows"], 120);
  EXPECT_EQ(metrics["scorers"][0]["scenes"], 8);
  EXPECT_GT(metrics["scorers"][0]["auc"].get<double>(), 0.9);
  EXPECT_EQ(metrics["scorers"][0]["reliability"].size(), 10u);

  const test::CommandResult no_piles =
      test::run_cli("grasp-model eval --model " + model + " --data " + (dir / "test").string() +
                    " --out " + (dir / "report_pile").string() + " --kind pile");
  EXPECT_NE(no_piles.exit_code, 0);  // the synthetic scenes are all packed
  EXPECT_NE(no_piles.output.find("of scene kind 'pile'"), std::string::npos) << no_piles.output;
  const test::CommandResult packed =
      test::run_cli("grasp-model eval --model " + model + " --data " + (dir / "test").string() +
                    " --out " + (dir / "report_packed").string() + " --kind packed");
  ASSERT_EQ(packed.exit_code, 0) << packed.output;
  EXPECT_NE(packed.output.find("- scene kind: packed"), std::string::npos) << packed.output;
  EXPECT_NE(packed.output.find("| model | 120 |"), std::string::npos) << packed.output;

  const test::CommandResult json_eval =
      test::run_cli("grasp-model eval --model " + model + " --data " + (dir / "test").string() +
                    " --out " + (dir / "report2").string() + " --json");
  ASSERT_EQ(json_eval.exit_code, 0) << json_eval.output;
  EXPECT_EQ(Json::parse(json_eval.output)["scorers"][0]["rows"], 120);
}

TEST(GraspModelCli, ErrorsAreOneLineAndNonZero) {
  const fs::path dir = test_dir();
  write_synthetic(dir / "data", 0, 4, 10, 10);
  write_text(dir / "bad.json", "{ not json");
  const test::CommandResult r =
      test::run_cli("grasp-model eval --model " + (dir / "bad.json").string() + " --data " +
                    (dir / "data").string() + " --out " + (dir / "out").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("bad.json"), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;

  write_text(dir / "data" / "part-000.jsonl", "{\"scene\": \"cut");
  const test::CommandResult t =
      test::run_cli("grasp-model train --data " + (dir / "data").string() + " --out " +
                    (dir / "m.json").string());
  EXPECT_NE(t.exit_code, 0);
  EXPECT_NE(t.output.find("part-000.jsonl:1"), std::string::npos) << t.output;
}

TEST(GraspModelCli, DropFeatureTrainsOnTheOthersAndEvalWritesPredictions) {
  const fs::path dir = test_dir();
  write_synthetic(dir / "data", 0, 8, 10, 14);
  const std::string model = (dir / "m.json").string();
  const test::CommandResult t =
      test::run_cli("--json grasp-model train --data " + (dir / "data").string() + " --out " +
                    model + " --rounds 20 --drop-feature f4");
  ASSERT_EQ(t.exit_code, 0) << t.output;
  EXPECT_EQ(GraspQualityModel::load(model).feature_names(),
            (std::vector<std::string>{"f0", "f1", "f2", "f3", "f5"}));
  // The data has one feature more than the model: its columns are scored.
  const test::CommandResult e =
      test::run_cli("grasp-model eval --model " + model + " --data " + (dir / "data").string() +
                    " --out " + (dir / "report").string());
  ASSERT_EQ(e.exit_code, 0) << e.output;
  const std::string csv = read_bytes(dir / "report" / "predictions.csv");
  EXPECT_EQ(csv.rfind("scene,engine,candidate,object,kind,outcome,label,model,analytic\n", 0), 0u);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 80);

  const test::CommandResult bad =
      test::run_cli("grasp-model train --data " + (dir / "data").string() + " --out " + model +
                    " --drop-feature no_such_feature");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.output.find("'no_such_feature'"), std::string::npos) << bad.output;
  EXPECT_EQ(std::count(bad.output.begin(), bad.output.end(), '\n'), 1) << bad.output;
}

TEST(GraspDataCli, FeaturizeNamesTheMissingSceneFileOnOneLine) {
  const fs::path dir = test_dir();
  write_synthetic(dir / "data", 0, 2, 3, 15);
  fs::create_directories(dir / "data" / "scenes");
  write_text(dir / "spec.yaml", "name: t\nkinds: [packed]\nfirst_seed: 4100\nscenes: 2\n");
  const test::CommandResult r =
      test::run_cli("grasp-data featurize --spec " + (dir / "spec.yaml").string() + " --in " +
                    (dir / "data").string() + " --out " + (dir / "out").string());
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("packed-0.json"), std::string::npos) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 1) << r.output;
}

// ---- paired labels of two engines (grasp-data agreement) ----

// Rows of one engine in memory: (scene, candidate, label, outcome, object).
struct PairRow {
  std::string scene;
  int candidate;
  int label;
  std::string outcome;
  std::string object;
};

void add_rows(GraspDataset* d, const std::string& engine, const std::vector<PairRow>& rows) {
  if (d->feature_names.empty()) d->feature_names = {"f0"};
  for (const PairRow& r : rows) {
    d->features.push_back(0.0f);
    d->labels.push_back(r.label);
    d->groups.push_back(r.scene);
    d->engines.push_back(engine);
    d->candidates.push_back(r.candidate);
    d->analytic_quality.push_back(0.5);
    d->outcomes.push_back(r.outcome);
    d->objects.push_back(r.object);
    d->kinds.push_back("packed");
  }
}

TEST(LabelAgreement, KappaOfAHandComputedTable) {
  LabelConfusion c;
  c.counts[1][1] = 889;  // both hold
  c.counts[1][0] = 53;   // A holds, B drops
  c.counts[0][1] = 14;
  c.counts[0][0] = 244;
  EXPECT_EQ(c.pairs(), 1200u);
  EXPECT_DOUBLE_EQ(c.agreement(), 1133.0 / 1200.0);
  const double p_e = (942.0 * 903.0 + 258.0 * 297.0) / (1200.0 * 1200.0);
  EXPECT_NEAR(c.kappa(), (1133.0 / 1200.0 - p_e) / (1.0 - p_e), 1e-12);
  EXPECT_NEAR(c.kappa(), 0.8432, 1e-4);
}

TEST(LabelAgreement, KappaIsUndefinedWithoutPairsOrWithOneLabelOnly) {
  LabelConfusion none;
  EXPECT_TRUE(std::isnan(none.agreement()));
  EXPECT_TRUE(std::isnan(none.kappa()));
  LabelConfusion all_hold;
  all_hold.counts[1][1] = 5;
  EXPECT_DOUBLE_EQ(all_hold.agreement(), 1.0);
  EXPECT_TRUE(std::isnan(all_hold.kappa()));
  LabelConfusion opposite;  // always disagree, balanced: kappa -1
  opposite.counts[1][0] = 3;
  opposite.counts[0][1] = 3;
  EXPECT_DOUBLE_EQ(opposite.kappa(), -1.0);
}

TEST(LabelAgreement, PairsRowsBySceneAndCandidate) {
  GraspDataset d;
  add_rows(&d, "ode",
           {{"s1", 0, 1, "success", "lemon"},
            {"s1", 1, 1, "success", "lemon"},
            {"s1", 2, 0, "collision", "mug"},
            {"s2", 0, 1, "success", "mug"},
            {"s2", 9, 1, "success", "mug"}});  // no simbody row
  add_rows(&d, "simbody",
           {{"s2", 0, 1, "success", "mug"},  // another order than ODE's
            {"s1", 2, 0, "collision", "mug"},
            {"s1", 1, 0, "slipped", "lemon"},
            {"s1", 0, 1, "success", "lemon"},
            {"s3", 0, 0, "missed", "mug"}});  // no ODE row
  const LabelAgreement a = compare_engine_labels(d, "ode", "simbody");
  EXPECT_EQ(a.overall.pairs(), 4u);
  EXPECT_EQ(a.overall.counts[1][1], 2u);
  EXPECT_EQ(a.overall.counts[1][0], 1u);
  EXPECT_EQ(a.overall.counts[0][0], 1u);
  EXPECT_EQ(a.same_outcome, 3u);
  EXPECT_EQ(a.unpaired_a, 1u);
  EXPECT_EQ(a.unpaired_b, 1u);
  EXPECT_EQ(a.scenes, 2u);
  ASSERT_EQ(a.by_outcome_a.count("success"), 1u);
  EXPECT_EQ(a.by_outcome_a.at("success").pairs, 3u);
  EXPECT_EQ(a.by_outcome_a.at("success").same_label, 2u);
  EXPECT_EQ(a.by_outcome_a.at("success").b_outcomes.at("slipped"), 1u);
  EXPECT_EQ(a.by_object.at("lemon").pairs(), 2u);
  EXPECT_EQ(a.by_object.at("mug").pairs(), 2u);
  const std::string md = label_agreement_markdown(a, 2);
  EXPECT_NE(md.find("| success | 2 | 1 |"), std::string::npos) << md;
  // Lemon: ODE holds both, Simbody one: chance agreement equals the observed one, kappa 0.
  EXPECT_NE(md.find("| lemon | 2 | 1 | 2 | 1 | 0.00 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| mug | 2 | 2 | 1 | 1 | 1.00 |"), std::string::npos) << md;
  const Json j = Json::parse(label_agreement_json(a));
  EXPECT_EQ(j["overall"]["pairs"], 4);
  EXPECT_DOUBLE_EQ(j["by_object"]["lemon"]["kappa"].get<double>(), 0.0);
  EXPECT_EQ(label_agreement_markdown(a, 3).find("| 1.00 |"), std::string::npos);  // too few pairs
}

TEST(LabelAgreement, RejectsDuplicateRowsSameEnginesAndNoPairs) {
  GraspDataset d;
  add_rows(&d, "ode", {{"s1", 0, 1, "success", "x"}, {"s1", 0, 0, "slipped", "x"}});
  add_rows(&d, "simbody", {{"s1", 0, 1, "success", "x"}});
  EXPECT_THROW(compare_engine_labels(d, "ode", "simbody"), InputError);
  EXPECT_THROW(compare_engine_labels(d, "simbody", "simbody"), InputError);
  GraspDataset apart;
  add_rows(&apart, "ode", {{"s1", 0, 1, "success", "x"}});
  add_rows(&apart, "simbody", {{"s2", 0, 1, "success", "x"}});
  try {
    compare_engine_labels(apart, "ode", "simbody");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("--backend"), std::string::npos) << e.what();
  }
}

TEST(GraspDataCli, AgreementPairsTheLabelFilesOfBothEngines) {
  const fs::path base = test_dir();
  const fs::path dir = base / "data";
  write_dataset_json(dir, 1);
  Json a = row("s1", "ode", 0, 1, {1.0}, 0.5), b = row("s1", "simbody", 0, 0, {1.0}, 0.5);
  a["object"] = "014_lemon";
  b["object"] = "014_lemon";
  write_text(dir / "ode.jsonl", a.dump() + "\n" + row("s1", "ode", 1, 1, {1.0}, 0.5).dump() + "\n");
  write_text(dir / "simbody.jsonl",
             b.dump() + "\n" + row("s1", "simbody", 1, 1, {1.0}, 0.5).dump() + "\n");
  const fs::path out = base / "agreement";
  const test::CommandResult r =
      test::run_cli("grasp-data agreement --data " + dir.string() + " --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("Agreement 50.0 %"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("| 014_lemon | 1 | 0 | 1 | 0 | - |"), std::string::npos) << r.output;
  EXPECT_EQ(Json::parse(read_bytes(out / "agreement.json"))["overall"]["pairs"], 2);
  EXPECT_EQ(read_bytes(out / "agreement.md"), r.output);

  const test::CommandResult same =
      test::run_cli("grasp-data agreement --data " + dir.string() + " --engines ode ode");
  EXPECT_NE(same.exit_code, 0);
  EXPECT_EQ(std::count(same.output.begin(), same.output.end(), '\n'), 1) << same.output;
}

TEST(GraspDataset, FilterByKindKeepsTheRowsOfThatSceneKind) {
  const fs::path dir = test_dir() / "data";
  write_dataset_json(dir, 1);
  Json pile = row("pile-3", "ode", 0, 0, {1.0}, 0.5);
  pile["kind"] = "pile";
  Json unnamed = row("x-4", "ode", 0, 1, {1.0}, 0.5);
  unnamed.erase("kind");
  write_text(dir / "a.jsonl", row("packed-2", "ode", 0, 1, {1.0}, 0.5).dump() + "\n" + pile.dump() +
                                  "\n" + unnamed.dump() + "\n");
  const GraspDataset d = load_grasp_dataset(dir.string());
  EXPECT_EQ(d.kinds, (std::vector<std::string>{"packed", "pile", ""}));
  EXPECT_EQ(filter_by_kind(d, "pile").groups, (std::vector<std::string>{"pile-3"}));
  EXPECT_EQ(filter_by_kind(d, "packed").groups, (std::vector<std::string>{"packed-2"}));
  EXPECT_EQ(filter_by_kind(d, "").rows(), 3u);
  EXPECT_EQ(filter_by_kind(d, "tabletop").rows(), 0u);
}

TEST(GraspDataset, DropFeaturesKeepsTheOthersInOrder) {
  const fs::path dir = test_dir();
  write_synthetic(dir / "data", 0, 2, 5, 13);
  const GraspDataset d = load_grasp_dataset((dir / "data").string());
  const GraspDataset kept = drop_features(d, {d.feature_names[1], d.feature_names[4]});
  ASSERT_EQ(kept.num_features(), d.num_features() - 2);
  EXPECT_EQ(kept.feature_names, (std::vector<std::string>{d.feature_names[0], d.feature_names[2],
                                                          d.feature_names[3], d.feature_names[5]}));
  ASSERT_EQ(kept.rows(), d.rows());
  EXPECT_EQ(kept.labels, d.labels);
  for (std::size_t r = 0; r < d.rows(); ++r) {
    const float* a = &d.features[r * d.num_features()];
    const float* b = &kept.features[r * kept.num_features()];
    EXPECT_EQ(b[0], a[0]);
    EXPECT_EQ(b[1], a[2]);
    EXPECT_EQ(b[2], a[3]);
    // NaN (missing) stays NaN.
    EXPECT_TRUE(std::isnan(a[5]) ? std::isnan(b[3]) : b[3] == a[5]);
  }
  EXPECT_EQ(drop_features(d, {}).features.size(), d.features.size());
  try {
    drop_features(d, {"no_such_feature"});
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'no_such_feature'"), std::string::npos) << e.what();
  }
}

TEST(GraspDataset, ObjectIsOptionalButMustBeAString) {
  const fs::path dir = test_dir() / "data";
  write_dataset_json(dir, 1);
  Json named = row("s1", "ode", 0, 1, {1.0}, 0.5);
  named["object"] = "025_mug";
  write_text(dir / "a.jsonl", named.dump() + "\n" + row("s1", "ode", 1, 0, {1.0}, 0.5).dump());
  const GraspDataset d = load_grasp_dataset(dir.string());
  EXPECT_EQ(d.objects, (std::vector<std::string>{"025_mug", ""}));
  named["object"] = 7;
  write_text(dir / "a.jsonl", named.dump() + "\n");
  try {
    load_grasp_dataset(dir.string());
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("a.jsonl:1: field 'object'"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace nbvgrasp::grasp
