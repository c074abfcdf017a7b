// `nbvgrasp scene generate` and `nbvgrasp grasp` end to end.

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "cli_runner.hpp"

namespace nbvgrasp {
namespace {

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("nbvgrasp_physics_cli_" + name)).string();
}

TEST(PhysicsCli, SceneGenerateWritesTheSameSceneForTheSameSeed) {
  const std::string a = temp_path("a.json"), b = temp_path("b.json");
  const auto r1 = test::run_cli("--json scene generate --seed 5 --out " + a);
  ASSERT_EQ(r1.exit_code, 0) << r1.output;
  const auto j = nlohmann::json::parse(r1.output);
  EXPECT_GE(j["occlusion"].get<double>(), 0.7);
  EXPECT_GE(j["objects"].get<int>(), 4);
  const auto r2 = test::run_cli("--json scene generate --seed 5 --out " + b);
  ASSERT_EQ(r2.exit_code, 0) << r2.output;
  EXPECT_EQ(read_file(a), read_file(b));
  std::remove(a.c_str());
  std::remove(b.c_str());
}

TEST(PhysicsCli, GraspPrintsTheOutcomeAsJson) {
  // The tomato soup can of simple_three.json (at 0.46, -0.06; 10.2 cm tall): top-down, 2 cm below
  // its top, closing along world x. (Closing along y is infeasible: the 20 cm-wide palm would reach
  // y = +0.04, 4 mm into the cracker box standing at y >= 0.036, already at the pregrasp.)
  const std::string scene = std::string(NBVGRASP_TEST_DATA_DIR) + "/scenes/simple_three.json";
  const auto r =
      test::run_cli("--json grasp --scene " + scene +
                    " --grasp 0.46,-0.06,0.0813,0.70710678,0.70710678,0,0,0.068 --backend ode");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["outcome"], "success") << r.output;
  EXPECT_GT(j["evidence"]["target_lift"].get<double>(), 0.05);
}

TEST(PhysicsCli, GraspWhosePalmOverlapsTheNeighbourIsACollision) {
  // The same grasp closing along world y (camera facing away from the robot; the pose is executed
  // as given): the palm hits the cracker box before the approach.
  const std::string scene = std::string(NBVGRASP_TEST_DATA_DIR) + "/scenes/simple_three.json";
  const auto r = test::run_cli("--json grasp --scene " + scene +
                               " --grasp 0.46,-0.06,0.0813,1,0,0,0,0.068 --backend ode");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto j = nlohmann::json::parse(r.output);
  EXPECT_EQ(j["outcome"], "collision") << r.output;
  EXPECT_NE(j["evidence"]["collision"].get<std::string>().find("003_cracker_box"),
            std::string::npos)
      << r.output;
}

TEST(PhysicsCli, BadArgumentsAreOneLineErrors) {
  const std::string scene = std::string(NBVGRASP_TEST_DATA_DIR) + "/scenes/simple_three.json";
  auto r = test::run_cli("grasp --scene " + scene + " --grasp 0.5,0,0.1,0,1,0,0 --backend ode");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("8 numbers"), std::string::npos) << r.output;
  r = test::run_cli("grasp --scene " + scene + " --grasp 0.5,0,0.1,0,1,0,0,0.05 --backend bullet");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("known backends:"), std::string::npos) << r.output;
  r = test::run_cli("scene generate --seed 1 --kind heap --out " + temp_path("x.json"));
  EXPECT_NE(r.exit_code, 0) << r.output;
}

}  // namespace
}  // namespace nbvgrasp
