// Perception kernels: TSDF integration of one 640x480 depth image into 40^3 (target <=
// 0.3 ms median, single thread) and semantic integration of a 20k-pixel mask (target <= 0.5 ms).

#include <benchmark/benchmark.h>

#include <algorithm>

#include "../tests/perception_test_scenes.hpp"
#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/perception/detector.hpp"
#include "nbvgrasp/perception/semantic_grid.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"

namespace nbvgrasp {
namespace {

const Eigen::Vector3d kCenter(0.5, 0.0, 0.1);

// A cluttered tabletop: table plane z = 0 plus a few boxes and spheres inside W.
test::AnalyticScene clutter() {
  test::AnalyticScene s;
  s.table = true;
  s.table_z = 0.0;
  s.shapes.push_back(test::sphere({0.50, 0.00, 0.045}, 0.045, "ball"));
  s.shapes.push_back(test::box({0.43, 0.06, 0.04}, {0.03, 0.025, 0.04}, "box"));
  s.shapes.push_back(test::box({0.57, -0.07, 0.03}, {0.04, 0.03, 0.03}, "box"));
  s.shapes.push_back(test::sphere({0.58, 0.08, 0.03}, 0.03, "ball"));
  return s;
}

// The initial view of the paper's protocol: robot side, 40 deg elevation, 0.45 m from the centre.
perception::Observation initial_frame() {
  return clutter().render(PinholeIntrinsics(),
                          hemisphere_view(kCenter, 0.45, M_PI, deg_to_rad(40)));
}

void BM_TsdfIntegrate(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const perception::Observation obs = initial_frame();
  const GridSpec grid(Eigen::Vector3d(0.35, -0.15, -0.05), 0.3, n);
  perception::TsdfVolume vol(grid, 4 * grid.voxel_size());
  for (auto _ : state) {
    vol.integrate(obs.depth, obs.intrinsics, obs.T_world_camera);
    benchmark::DoNotOptimize(vol.values().data());
  }
  state.counters["observed"] = static_cast<double>(vol.observed_count());
}
BENCHMARK(BM_TsdfIntegrate)->Arg(40)->Arg(80)->Unit(benchmark::kMicrosecond);

void BM_SemanticIntegrate(benchmark::State& state) {
  const perception::Observation obs = initial_frame();
  // 20k pixels whose surface point lies in W: every object pixel, then table pixels inside W.
  Mask mask(obs.depth.width, obs.depth.height, 0);
  const Aabb w(Eigen::Vector3d(0.35, -0.15, -0.05), Eigen::Vector3d(0.65, 0.15, 0.25));
  int count = 0;
  for (int pass = 0; pass < 2; ++pass)
    for (int v = 0; v < obs.depth.height; ++v)
      for (int u = 0; u < obs.depth.width && count < 20000; ++u) {
        const std::uint16_t l = obs.instance.at(u, v);
        if (mask.at(u, v) ||
            (pass == 0 ? l < perception::kFirstObjectLabel : l != perception::kTableLabel))
          continue;
        const Eigen::Vector3d p =
            obs.T_world_camera * obs.intrinsics.back_project(u, v, obs.depth.at(u, v));
        if (!w.contains(p)) continue;
        mask.at(u, v) = 1;
        ++count;
      }
  if (count != 20000) {
    state.SkipWithError("mask has fewer than 20000 pixels");
    return;
  }
  const std::vector<perception::Detection> dets = {{"ball", 0.9, mask}};
  perception::SemanticGrid grid(GridSpec(Eigen::Vector3d(0.35, -0.15, -0.05), 0.3, 40));
  for (auto _ : state) {
    grid.integrate(obs, dets, 0.3);
    benchmark::DoNotOptimize(grid.labels().data());
  }
  state.counters["labelled"] = static_cast<double>(grid.labelled_count());
}
BENCHMARK(BM_SemanticIntegrate)->Unit(benchmark::kMicrosecond);

void BM_OracleDetect(benchmark::State& state) {
  perception::register_builtin_detectors();
  const perception::Observation obs = initial_frame();
  auto det = perception::make_detector("oracle", DetectorConfig(), 1);
  for (auto _ : state) benchmark::DoNotOptimize(det->detect(obs, "ball"));
}
BENCHMARK(BM_OracleDetect)->Unit(benchmark::kMicrosecond);

perception::TsdfVolume integrated_volume(int n) {
  const GridSpec grid(Eigen::Vector3d(0.35, -0.15, -0.05), 0.3, n);
  perception::TsdfVolume vol(grid, 4 * grid.voxel_size());
  const test::AnalyticScene scene = clutter();
  for (int a = 0; a < 5; ++a) {
    const Pose T =
        hemisphere_view(kCenter, 0.45, M_PI + (a - 2) * 0.5, deg_to_rad(40 + 10 * (a % 2)));
    const perception::Observation obs = scene.render(PinholeIntrinsics(), T);
    vol.integrate(obs.depth, obs.intrinsics, T);
  }
  return vol;
}

void BM_VgnGrid(benchmark::State& state) {
  const perception::TsdfVolume vol = integrated_volume(40);
  for (auto _ : state) benchmark::DoNotOptimize(vol.vgn_grid());
}
BENCHMARK(BM_VgnGrid)->Unit(benchmark::kMicrosecond);

void BM_ExtractSurface(benchmark::State& state) {
  const perception::TsdfVolume vol = integrated_volume(static_cast<int>(state.range(0)));
  std::size_t faces = 0;
  for (auto _ : state) {
    const TriangleMesh m = vol.extract_surface();
    faces = m.faces.size();
    benchmark::DoNotOptimize(m.vertices.data());
  }
  state.counters["faces"] = static_cast<double>(faces);
}
BENCHMARK(BM_ExtractSurface)->Arg(40)->Arg(80)->Unit(benchmark::kMillisecond);

void BM_TsdfGradient(benchmark::State& state) {
  const perception::TsdfVolume vol = integrated_volume(40);
  const std::vector<Eigen::Vector3d> pts = vol.surface_points();
  for (auto _ : state)
    for (const auto& p : pts) benchmark::DoNotOptimize(vol.gradient(p));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(pts.size()));
}
BENCHMARK(BM_TsdfGradient)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace nbvgrasp

BENCHMARK_MAIN();
