// `nbvgrasp eval --scene S.json --map DIR`: a map written from the ground truth itself scores
// perfectly; bad map directories are one-line errors.
#include <algorithm>
#include <filesystem>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"
#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/npy.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/eval/ground_truth.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::eval {
namespace {

namespace fs = std::filesystem;

const std::string kData = NBVGRASP_TEST_DATA_DIR;
const std::string kScene = kData + "/scenes/simple_three.json";

fs::path temp_dir(const std::string& name) {
  const auto dir = fs::temp_directory_path() / "nbvgrasp_eval_cli_test" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// The scene's ground truth on the default grid, as the command computes it.
GroundTruthVolume scene_truth(int* target) {
  const ObjectCatalog catalog = ObjectCatalog::load(kData + "/objects/catalog.json");
  const sim::Scene scene = sim::load_scene(kScene, catalog);
  std::vector<PosedMesh> posed;
  for (const auto& o : scene.objects)
    posed.push_back({&catalog.render_mesh(o.id), o.T_world_object});
  *target = scene.target_index;
  return compute_ground_truth(SceneGeometry(posed), Config{}.grid());
}

void write_perfect_map(const fs::path& dir, const std::string& prefix) {
  int target = 0;
  const GroundTruthVolume gt = scene_truth(&target);
  const Config config;
  const double trunc = config.tsdf.truncation_voxels * gt.grid().voxel_size();
  const std::size_t n = gt.grid().voxel_count();
  std::vector<float> tsdf(n), weight(n, 1.0f);
  std::vector<std::int32_t> labels(n, 0);
  for (std::size_t i = 0; i < n; ++i)
    tsdf[i] = static_cast<float>(std::clamp(gt.sdf_values()[i] / trunc, -1.0, 1.0));
  for (const std::uint32_t i : gt.surface_voxels(target)) labels[i] = 1;
  const std::size_t r = static_cast<std::size_t>(gt.grid().resolution());
  write_npy((dir / (prefix + "_tsdf.npy")).string(), tsdf, {r, r, r});
  write_npy((dir / (prefix + "_weight.npy")).string(), weight, {r, r, r});
  write_npy((dir / (prefix + "_labels.npy")).string(), labels, {r, r, r});
}

TEST(EvalCommand, MapOfTheTruthScoresPerfectly) {
  const fs::path dir = temp_dir("perfect");
  write_perfect_map(dir, "map");
  const auto r = test::run_cli("--json eval --scene " + kScene + " --map " + dir.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(r.output);
  const auto& m = j.at("metrics");
  EXPECT_DOUBLE_EQ(m.at("target_coverage").get<double>(), 1.0);
  EXPECT_LT(m.at("tsdf_rmse_voxels").get<double>(), 1e-5);
  EXPECT_DOUBLE_EQ(m.at("semantic_precision").get<double>(), 1.0);
  EXPECT_DOUBLE_EQ(m.at("semantic_recall").get<double>(), 1.0);
  EXPECT_TRUE(m.at("box_contains_target").get<bool>());
  EXPECT_EQ(j.at("target_index").get<int>(), 1);
}

TEST(EvalCommand, MissingMapDirectoryIsAnError) {
  const auto r = test::run_cli("eval --scene " + kScene + " --map /nonexistent/map_dir");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("/nonexistent/map_dir: not a directory"), std::string::npos) << r.output;
}

TEST(EvalCommand, TwoMapsNeedAPrefix) {
  const fs::path dir = temp_dir("two");
  write_perfect_map(dir, "a");
  write_perfect_map(dir, "b");
  const auto r = test::run_cli("eval --scene " + kScene + " --map " + dir.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("several maps (a, b)"), std::string::npos) << r.output;
  EXPECT_EQ(
      test::run_cli("eval --scene " + kScene + " --map " + dir.string() + " --prefix b").exit_code,
      0);
}

TEST(EvalCommand, GridOfTheWrongShapeNamesTheFile) {
  const fs::path dir = temp_dir("shape");
  write_npy((dir / "map_tsdf.npy").string(), std::vector<float>(8, 1.0f), {2, 2, 2});
  const auto r = test::run_cli("eval --scene " + kScene + " --map " + dir.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("map_tsdf.npy: shape (2, 2, 2)"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace nbvgrasp::eval
