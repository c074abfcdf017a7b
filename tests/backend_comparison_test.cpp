// Cross-engine comparison (docs/ENGINES.md): the statistics from hand-computed cases, and the real
// `nbvgrasp compare-backends` on two scenes with one grasp each, whose counts must add up.

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli_runner.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/experiment/backend_comparison.hpp"

namespace nbvgrasp {
namespace {

using sim::GraspOutcomeType;

sim::GraspComparison make_comparison(GraspOutcomeType a, GraspOutcomeType b, double slip_a = 0.0,
                                     double slip_b = 0.0) {
  sim::GraspComparison c;
  c.runs.resize(2);
  c.runs[0].backend = "ode";
  c.runs[1].backend = "simbody";
  c.runs[0].outcome.type = a;
  c.runs[1].outcome.type = b;
  c.runs[0].outcome.evidence.slip = slip_a;
  c.runs[1].outcome.evidence.slip = slip_b;
  c.runs[0].wall_time = 0.5;
  c.runs[1].wall_time = 1.5;
  return c;
}

TEST(CohensKappa, MatchesAHandComputedTable) {
  // p_o = 35/50, p_e = 0.5 * 0.6 + 0.5 * 0.4 = 0.5, kappa = (0.7 - 0.5) / 0.5.
  EXPECT_NEAR(sim::cohens_kappa(20, 15, 5, 10), 0.4, 1e-12);
}

TEST(CohensKappa, IsOneForPerfectAgreementAndNegativeForSystematicDisagreement) {
  EXPECT_NEAR(sim::cohens_kappa(7, 3, 0, 0), 1.0, 1e-12);
  EXPECT_NEAR(sim::cohens_kappa(0, 0, 5, 5), -1.0, 1e-12);
}

TEST(CohensKappa, IsUndefinedWhenBothRatersNeverVary) {
  EXPECT_TRUE(std::isnan(sim::cohens_kappa(4, 0, 0, 0)));
  EXPECT_TRUE(std::isnan(sim::cohens_kappa(0, 0, 0, 0)));
  EXPECT_THROW(sim::cohens_kappa(-1, 0, 0, 0), InputError);
}

TEST(SampleStats, MeanMedianAndMax) {
  const sim::SampleStats s = sim::sample_stats({3.0, 1.0, 2.0, 10.0});
  EXPECT_EQ(s.count, 4);
  EXPECT_DOUBLE_EQ(s.mean, 4.0);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.max, 10.0);
  EXPECT_EQ(sim::sample_stats({}).count, 0);
}

TEST(ComparisonSummary, CountsAddUpAndFollowTheOutcomes) {
  std::vector<sim::GraspComparison> v = {
      make_comparison(GraspOutcomeType::kSuccess, GraspOutcomeType::kSuccess, 0.001, 0.003),
      make_comparison(GraspOutcomeType::kSuccess, GraspOutcomeType::kSlipped),
      make_comparison(GraspOutcomeType::kMissed, GraspOutcomeType::kMissed),
      make_comparison(GraspOutcomeType::kCollision, GraspOutcomeType::kSuccess, 0.0, 0.005),
      make_comparison(GraspOutcomeType::kSlipped, GraspOutcomeType::kCollision)};
  const sim::ComparisonSummary s = sim::summarize_comparisons(v);
  EXPECT_EQ(s.grasps, 5);
  EXPECT_EQ(s.both_success, 1);
  EXPECT_EQ(s.first_only, 1);
  EXPECT_EQ(s.second_only, 1);
  EXPECT_EQ(s.both_fail, 2);
  EXPECT_EQ(s.both_success + s.both_fail + s.first_only + s.second_only, s.grasps);
  EXPECT_EQ(s.same_type, 2);
  EXPECT_EQ(s.outcome_counts[0].at("success"), 2);
  EXPECT_EQ(s.outcome_counts[1].at("success"), 2);
  EXPECT_EQ(s.outcome_counts[1].at("wrong-object"), 0);
  int total = 0;
  for (const auto& [type, n] : s.outcome_counts[0]) total += n;
  EXPECT_EQ(total, 5);
  EXPECT_EQ(s.confusion.at("success").at("slipped"), 1);
  // Slip statistics cover the successful grasps only.
  EXPECT_EQ(s.slip[1].count, 2);
  EXPECT_DOUBLE_EQ(s.slip[1].max, 0.005);
  EXPECT_DOUBLE_EQ(s.wall_time[1].mean, 1.5);
  EXPECT_NEAR(s.kappa, sim::cohens_kappa(1, 2, 1, 1), 1e-12);
  const std::string md = sim::summary_to_markdown(s);
  EXPECT_NE(md.find("Cohen's kappa"), std::string::npos);
  EXPECT_NO_THROW(nlohmann::json::parse(sim::summary_to_json(s)));
}

TEST(ComparisonSummary, MismatchedEngineListsAreAnError) {
  std::vector<sim::GraspComparison> v = {
      make_comparison(GraspOutcomeType::kSuccess, GraspOutcomeType::kSuccess)};
  v.push_back(v[0]);
  std::swap(v[1].runs[0], v[1].runs[1]);
  EXPECT_THROW(sim::summarize_comparisons(v), InputError);
  v.pop_back();
  v[0].runs.pop_back();
  EXPECT_THROW(sim::summarize_comparisons(v), InputError);
}

TEST(CompareBackendsCli, TwoScenesOneGraspEachCompleteAndCountsAddUp) {
  const std::filesystem::path out =
      std::filesystem::temp_directory_path() / "nbvgrasp_compare_backends_test";
  std::filesystem::remove_all(out);
  const std::string data = NBVGRASP_TEST_DATA_DIR;
  const test::CommandResult r = test::run_cli(
      "compare-backends --grasps-per-scene 1 --out " + out.string() + " --scene " + data +
      "/scenes/simple_three.json --scene " + data + "/scenes/occluded_soup_can.json");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::ifstream lines(out / "comparisons.jsonl");
  int n = 0;
  std::string line;
  while (std::getline(lines, line)) {
    const auto j = nlohmann::json::parse(line);
    EXPECT_TRUE(j["engines"].contains("ode") && j["engines"].contains("simbody")) << line;
    ++n;
  }
  std::ifstream sf(out / "summary.json");
  const auto s = nlohmann::json::parse(sf);
  EXPECT_EQ(s["scenes"], 2);
  EXPECT_EQ(s["grasps"], n);
  EXPECT_EQ(n + s["scenes_without_grasps"].get<int>(), 2) << "one grasp per scene with a grasp";
  const auto& a = s["agreement"];
  EXPECT_EQ(a["both_success"].get<int>() + a["both_fail"].get<int>() + a["ode_only"].get<int>() +
                a["simbody_only"].get<int>(),
            n);
  for (const char* engine : {"ode", "simbody"}) {
    int total = 0;
    for (const auto& [type, count] : s["engines"][engine]["outcomes"].items())
      total += count.get<int>();
    EXPECT_EQ(total, n) << engine;
  }
  EXPECT_TRUE(std::filesystem::exists(out / "summary.md"));
  EXPECT_TRUE(std::filesystem::exists(out / "scenes" / "scene_000.json"));
  EXPECT_TRUE(std::filesystem::exists(out / "scenes" / "scene_001.json"));
}

TEST(CompareBackendsCli, ABadEngineListIsAOneLineError) {
  const test::CommandResult r =
      test::run_cli("compare-backends --backends ode,bullet --out /tmp/x");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("bullet"), std::string::npos) << r.output;
  const test::CommandResult same =
      test::run_cli("compare-backends --backends ode,ode --out /tmp/x");
  EXPECT_NE(same.exit_code, 0);
}

}  // namespace
}  // namespace nbvgrasp
