// Planning and kinematics kernels; results in docs/PERFORMANCE.md.
//  - BM_InformationGain64: rear-side gains (eq. 2-4) of the 64 Fibonacci hemisphere candidates on a
//    realistic map: the YCB scene data/scenes/occluded_soup_can.json rendered and integrated from 3
//    views. Target: <= 20 ms median, single thread. Counters: per-candidate time, voxel steps/s.
//    The ray cache is warm after the first iteration, as at a trial's later decisions;
//    BM_InformationGain64Cold empties it before each iteration (a trial's first decision).
//  - BM_InverseKinematics: one IK solve of a random reachable TCP pose from "ready". Target <= 0.2
//  ms.
#include <algorithm>

#include <benchmark/benchmark.h>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/core/rng.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"
#include "nbvgrasp/planning/information_gain.hpp"
#include "nbvgrasp/planning/view_sampler.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/rgbd_renderer.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace {

using namespace nbvgrasp;

struct MapFixture {
  Config config;
  perception::TsdfVolume tsdf{config};
  std::vector<Pose> candidates;
  VoxelBox target_box;

  MapFixture() {
    const ObjectCatalog catalog = ObjectCatalog::load(default_data_dir() + "/objects/catalog.json");
    const sim::Scene scene =
        sim::load_scene(default_data_dir() + "/scenes/occluded_soup_can.json", catalog);
    const sim::RgbdRenderer renderer(scene, catalog);
    const Eigen::Vector3d c = config.workspace.center();
    const double r = config.planner.hemisphere_radius;
    const auto& cam = config.camera;
    // Three views of a trial's first steps: the robot side and two views to its left and right.
    for (const auto& [az, el] : {std::pair{180.0, 50.0}, {130.0, 45.0}, {230.0, 45.0}}) {
      const Pose T = hemisphere_view(c, r, deg_to_rad(az), deg_to_rad(el));
      const sim::RgbdFrame f = renderer.render(T, cam.intrinsics, cam.near, cam.far,
                                               sim::RenderChannels::kDepthInstance);
      tsdf.integrate(f.depth, cam.intrinsics, T, config.tsdf.max_depth);
    }
    // The 64 Fibonacci directions, unfiltered (no IK), so that exactly 64 candidates are scored.
    planning::ViewSampler sampler(
        planning::ViewSamplerOptions::from_config(config),
        [](const Pose&, const planning::Joints& q) { return std::optional(q); });
    for (const auto& [az, el] : sampler.directions())
      candidates.push_back(hemisphere_view(c, r, az, el));
    // B_t: the target's region (the soup can at (0.58, -0.05), 6.6 cm wide, 10 cm tall).
    target_box.lo = config.grid().voxel_of(Eigen::Vector3d(0.545, -0.085, 0.0));
    target_box.hi = config.grid().voxel_of(Eigen::Vector3d(0.615, -0.015, 0.10));
  }
};

MapFixture& map_fixture() {
  static MapFixture f;
  return f;
}

// `cold`: the ray cache is emptied before every iteration (a trial's first decision, or a pose
// never scored before); otherwise the 64 poses' traversals are remembered from the first iteration
// on, as in a trial's later decisions.
void information_gain_64(benchmark::State& state, bool cold) {
  MapFixture& f = map_fixture();
  // Argument: the ray stride in pixels (0 = the automatic default, 7 px at R_s; 6 px is the densest
  // stride whose spacing at R_s stays below a voxel).
  planning::InformationGainOptions options =
      planning::InformationGainOptions::from_config(f.config);
  options.ray_stride_px = static_cast<int>(state.range(0));
  planning::InformationGain ig(f.config.grid(), f.config.camera.intrinsics, options);
  std::int64_t steps = 0, rays = 0, counted = 0;
  for (auto _ : state) {
    if (cold) ig.clear_ray_cache();
    const planning::GainResult r =
        ig.evaluate_views(f.tsdf, f.candidates, f.target_box, f.config.planner.alpha);
    benchmark::DoNotOptimize(r.best);
    steps += r.voxel_steps;
    rays += r.rays;
    counted = 0;
    for (const auto& g : r.gains) counted += g.counted;
  }
  const double n = static_cast<double>(f.candidates.size());
  state.counters["candidates"] = n;
  state.counters["per_candidate"] = benchmark::Counter(
      n, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  state.counters["voxel_steps_per_s"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kIsRate);
  state.counters["steps_per_candidate"] = static_cast<double>(steps) / state.iterations() / n;
  state.counters["rays_per_candidate"] = static_cast<double>(rays) / state.iterations() / n;
  state.counters["rear_voxels_all_views"] = static_cast<double>(counted);
  state.counters["observed_voxels"] = static_cast<double>(f.tsdf.observed_count());
  state.counters["ray_cache_MiB"] = static_cast<double>(ig.cached_bytes()) / (1 << 20);
}

void BM_InformationGain64(benchmark::State& state) { information_gain_64(state, false); }
void BM_InformationGain64Cold(benchmark::State& state) { information_gain_64(state, true); }

void BM_SetMap(benchmark::State& state) {
  MapFixture& f = map_fixture();
  planning::InformationGain ig(f.config.grid(), f.config.camera.intrinsics);
  for (auto _ : state) ig.set_map(f.tsdf);
}

struct IkFixture {
  robot::PandaModel panda = robot::PandaModel::load_default();
  std::vector<Pose> tcp_targets, camera_targets;
  IkFixture() {
    Rng rng = make_rng(1, "bm-ik");
    for (int i = 0; i < 512; ++i)
      tcp_targets.push_back(panda.forward(panda.random_configuration(rng), robot::Frame::kTcp));
    // Reachable hemisphere views (upright roll) as the view sampler asks for them.
    const Config config;
    planning::ViewSampler sampler(
        planning::ViewSamplerOptions::from_config(config),
        [](const Pose&, const planning::Joints& q) { return std::optional(q); });
    for (const auto& [az, el] : sampler.directions()) {
      const Pose T =
          hemisphere_view(config.workspace.center(), config.planner.hemisphere_radius, az, el);
      if (panda.solve_ik(T, robot::Frame::kCamera, panda.ready())) camera_targets.push_back(T);
    }
  }
};

IkFixture& ik_fixture() {
  static IkFixture f;
  return f;
}

void ik(benchmark::State& state, const std::vector<Pose>& targets, robot::Frame frame) {
  IkFixture& f = ik_fixture();
  std::size_t k = 0, failures = 0;
  for (auto _ : state) {
    const auto q = f.panda.solve_ik(targets[k++ % targets.size()], frame, f.panda.ready());
    failures += !q;
    benchmark::DoNotOptimize(q);
  }
  state.counters["failures"] = static_cast<double>(failures);
  state.counters["targets"] = static_cast<double>(targets.size());
}

void BM_InverseKinematics(benchmark::State& s) {
  ik(s, ik_fixture().tcp_targets, robot::Frame::kTcp);
}
void BM_InverseKinematicsHemisphereViews(benchmark::State& s) {
  ik(s, ik_fixture().camera_targets, robot::Frame::kCamera);
}

void BM_ForwardKinematics(benchmark::State& state) {
  IkFixture& f = ik_fixture();
  const robot::Joints q = f.panda.ready();
  for (auto _ : state) benchmark::DoNotOptimize(f.panda.forward(q, robot::Frame::kCamera));
}

void BM_ViewSampler64(benchmark::State& state) {
  IkFixture& f = ik_fixture();
  const Config config;
  planning::ViewSampler sampler(planning::ViewSamplerOptions::from_config(config),
                                [&](const Pose& T, const planning::Joints& seed) {
                                  return f.panda.solve_ik(T, robot::Frame::kCamera, seed);
                                });
  std::size_t kept = 0;
  for (auto _ : state) kept = sampler.sample(f.panda.ready()).size();
  state.counters["kept"] = static_cast<double>(kept);
}

BENCHMARK(BM_InformationGain64)
    ->Arg(0)
    ->Arg(6)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_InformationGain64Cold)
    ->Arg(0)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_SetMap)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_InverseKinematics)
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_InverseKinematicsHemisphereViews)
    ->Unit(benchmark::kMicrosecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_ForwardKinematics)->Unit(benchmark::kNanosecond);
BENCHMARK(BM_ViewSampler64)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
