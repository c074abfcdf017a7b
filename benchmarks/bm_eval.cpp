// Ground-truth kernels of module eval: occupancy + SDF of a 6-object YCB scene at 40^3,
// and the target occlusion test of the scene generator.
#include <cmath>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "nbvgrasp/core/camera.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/core/rng.hpp"
#include "nbvgrasp/eval/ground_truth.hpp"
#include "nbvgrasp/eval/visibility.hpp"

namespace nbvgrasp::eval {
namespace {

const ObjectCatalog& catalog() {
  static const ObjectCatalog c = ObjectCatalog::load(default_data_dir() + "/objects/catalog.json");
  return c;
}

// Six YCB objects resting upright on the table inside the workspace, about 2 cm apart.
std::vector<PosedMesh> six_objects(bool render) {
  const std::vector<std::string> ids = {"003_cracker_box",
                                        "005_tomato_soup_can",
                                        "006_mustard_bottle",
                                        "010_potted_meat_can",
                                        "025_mug",
                                        "013_apple"};
  const std::vector<Eigen::Vector2d> xy = {{0.43, -0.08}, {0.52, -0.09}, {0.60, -0.07},
                                           {0.44, 0.07},  {0.53, 0.06},  {0.60, 0.08}};
  std::vector<PosedMesh> out;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const ObjectInfo& info = catalog().get(ids[i]);
    Pose T = Pose::Identity();
    T.linear() = Eigen::AngleAxisd(0.7 * static_cast<double>(i), Eigen::Vector3d::UnitZ())
                     .toRotationMatrix();
    T.translation() = Eigen::Vector3d(xy[i].x(), xy[i].y(), -info.bbox_min.z());
    out.push_back({render ? &catalog().render_mesh(ids[i]) : &catalog().collision_mesh(ids[i]), T});
  }
  return out;
}

GridSpec workspace(int n) { return GridSpec(Eigen::Vector3d(0.35, -0.15, -0.05), 0.3, n); }

// Cold: AABB trees built from scratch (a new scene with new meshes), then occupancy + SDF.
void BM_GroundTruth(benchmark::State& state) {
  const bool render = state.range(0) != 0;
  const auto objects = six_objects(render);
  const GridSpec grid = workspace(40);
  for (auto _ : state) {
    const SceneGeometry scene(objects);
    const GroundTruthVolume gt = compute_ground_truth(scene, grid);
    benchmark::DoNotOptimize(gt.sdf_values().data());
  }
  state.SetLabel(render ? "render meshes (16k faces)" : "collision meshes (1.5k faces)");
}
// Wall time: the trees and the voxel slabs are built in parallel (TBB, all cores).
BENCHMARK(BM_GroundTruth)->Arg(1)->Arg(0)->UseRealTime()->Unit(benchmark::kMillisecond);

// Building the six MeshQuery objects alone, one after the other (CGAL surface mesh + AABB tree,
// distance hierarchy).
void BM_MeshQueryBuild(benchmark::State& state) {
  const auto objects = six_objects(state.range(0) != 0);
  for (auto _ : state)
    for (const auto& o : objects) benchmark::DoNotOptimize(MeshQuery(*o.mesh).face_count());
  state.SetLabel(state.range(0) ? "render meshes" : "collision meshes");
}
BENCHMARK(BM_MeshQueryBuild)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

// Warm: trees from a MeshQueryCache (the same catalog meshes in another scene): only the voxel
// pass.
void BM_GroundTruthCachedTrees(benchmark::State& state) {
  const bool render = state.range(0) != 0;
  const auto objects = six_objects(render);
  const GridSpec grid = workspace(static_cast<int>(state.range(1)));
  MeshQueryCache cache;
  const SceneGeometry scene(objects, true, 0.0, &cache);
  for (auto _ : state) {
    const GroundTruthVolume gt = compute_ground_truth(scene, grid);
    benchmark::DoNotOptimize(gt.sdf_values().data());
  }
  state.SetLabel(render ? "render meshes" : "collision meshes");
}
BENCHMARK(BM_GroundTruthCachedTrees)
    ->Args({1, 40})
    ->Args({0, 40})
    ->Args({1, 80})
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// The scene generator's acceptance test: 1000 samples of the mustard bottle from the initial view.
void BM_TargetOcclusion(benchmark::State& state) {
  const bool render = state.range(0) != 0;
  MeshQueryCache cache;
  const SceneGeometry scene(six_objects(render), true, 0.0, &cache);
  const Pose cam = hemisphere_view(Eigen::Vector3d(0.5, 0.0, 0.1), 0.45, M_PI, 40.0 * M_PI / 180.0);
  const PinholeIntrinsics K;
  double occluded = 0.0;
  for (auto _ : state) {
    Rng rng = make_rng(1, "occlusion");
    occluded = occluded_fraction(scene, 2, cam, K, 1000, rng);
    benchmark::DoNotOptimize(occluded);
  }
  state.counters["occluded"] = occluded;
  state.SetLabel(render ? "render meshes" : "collision meshes");
}
BENCHMARK(BM_TargetOcclusion)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

// One closest-point query on the mustard bottle at a given distance (mm) from its surface: the
// kernel of the SDF pass. Arg 1: render (16k faces) or collision (1.5k faces) mesh.
void BM_ClosestPoint(benchmark::State& state) {
  const bool render = state.range(1) != 0;
  const TriangleMesh& mesh = render ? catalog().render_mesh("006_mustard_bottle")
                                    : catalog().collision_mesh("006_mustard_bottle");
  const MeshQuery query(mesh);
  const double distance = static_cast<double>(state.range(0)) * 1e-3;
  Rng rng = make_rng(1, "closest");
  std::vector<Eigen::Vector3d> points;
  for (const auto& p : sample_surface(mesh, 1000, rng)) {
    const Eigen::Vector3d dir(normal(rng), normal(rng), normal(rng));
    points.push_back(p + distance * dir.normalized());
  }
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(query.closest_point(points[i++ % points.size()]));
}
BENCHMARK(BM_ClosestPoint)
    ->Args({2, 1})
    ->Args({10, 1})
    ->Args({25, 1})
    ->Args({2, 0})
    ->Args({10, 0})
    ->Args({25, 0});

}  // namespace
}  // namespace nbvgrasp::eval

BENCHMARK_MAIN();
