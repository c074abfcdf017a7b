// One policy update of the closed loop (ActiveGraspPlanner at the default config): fuse the tick's
// frame (oracle detector, TSDF, semantic grid), detect grasps on the map, eq. 6 filter, stability,
// information gain over the 64 candidates and the choice of x_d. The map is the shipped occluded
// scene after three frames of a trial's start; every iteration fuses one more pre-rendered frame
// from a short arc and ticks, as a trial does once per second. Rendering is the simulated sensor,
// not planner compute, and happens before the timing. docs/PERFORMANCE.md records the numbers
// (target: median <= 25 ms on one core).
//
// Run: build/benchmarks/bm_loop --benchmark_repetitions=5 --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>

#include <memory>
#include <vector>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/loop/active_grasp_planner.hpp"
#include "nbvgrasp/perception/observation.hpp"
#include "nbvgrasp/planning/view_sampler.hpp"
#include "nbvgrasp/sim/rgbd_renderer.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp {
namespace {

struct TickFixture {
  Config config;
  ObjectCatalog catalog = ObjectCatalog::load(default_data_dir() + "/objects/catalog.json");
  sim::Scene scene =
      sim::load_scene(default_data_dir() + "/scenes/occluded_soup_can.json", catalog);
  std::vector<perception::Observation> frames;
  std::vector<planning::ViewCandidate> candidates;

  TickFixture() {
    const sim::RgbdRenderer renderer(scene, catalog);
    const Eigen::Vector3d c = config.workspace.center();
    const double r = config.planner.hemisphere_radius;
    std::vector<std::string> classes(perception::kFirstObjectLabel + scene.objects.size(), "");
    for (std::size_t i = 0; i < scene.objects.size(); ++i)
      classes[perception::kFirstObjectLabel + i] = catalog.get(scene.objects[i].id).class_name;
    // The initial view, then 5 cm steps along an arc: the frames a 1 Hz loop fuses at its ticks.
    for (int k = 0; k < 16; ++k) {
      const Pose T = hemisphere_view(c, r, deg_to_rad(180.0 - 6.4 * k), deg_to_rad(40.0 + 2.0 * k));
      sim::RgbdFrame f = renderer.render(T, config.camera.intrinsics, config.camera.near,
                                         config.camera.far, sim::RenderChannels::kDepthInstance);
      perception::Observation obs;
      obs.depth = std::move(f.depth);
      obs.instance = std::move(f.instance);
      obs.instance_classes = classes;
      obs.intrinsics = f.intrinsics;
      obs.T_world_camera = T;
      frames.push_back(std::move(obs));
    }
    // The 64 Fibonacci directions, unfiltered (no IK), so that exactly 64 candidates are scored.
    planning::ViewSampler sampler(
        planning::ViewSamplerOptions::from_config(config),
        [](const Pose&, const planning::Joints& q) { return std::optional(q); });
    for (const auto& [az, el] : sampler.directions()) {
      planning::ViewCandidate v;
      v.T_world_camera = hemisphere_view(c, r, az, el);
      v.index = static_cast<int>(candidates.size());
      candidates.push_back(v);
    }
  }
};

void BM_PlannerTick(benchmark::State& state) {
  static TickFixture f;
  Config config = f.config;
  config.planner.max_views = 1000;       // never abort on the budget
  config.grasp.stability_window = 1000;  // never stable: every tick plans
  config.planner.reached_radius = 0.0;   // score all 64 candidates every tick
  loop::ActiveGraspPlanner planner(config, f.scene.target_class, 0);
  planner.set_candidates(f.candidates);
  for (int k = 0; k < 3; ++k) {
    planner.integrate(f.frames[static_cast<std::size_t>(k)]);
    planner.tick(f.frames[static_cast<std::size_t>(k)].T_world_camera);
  }
  std::size_t k = 3;
  double fuse_ms = 0, grasp_ms = 0, policy_ms = 0;
  for (auto _ : state) {
    const perception::Observation& obs = f.frames[k];
    k = k + 1 < f.frames.size() ? k + 1 : 3;
    const loop::FrameResult fused = planner.integrate(obs);
    const loop::TickResult tick = planner.tick(obs.T_world_camera);
    fuse_ms += fused.detect_ms + fused.tsdf_ms + fused.semantic_ms;
    grasp_ms += tick.grasp_ms;
    policy_ms += tick.policy_ms;
    benchmark::DoNotOptimize(tick.target);
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["fuse_ms"] = fuse_ms / n;
  state.counters["grasp_ms"] = grasp_ms / n;
  state.counters["policy_ms"] = policy_ms / n;
}
BENCHMARK(BM_PlannerTick)->Unit(benchmark::kMillisecond)->MinTime(3.0);

}  // namespace
}  // namespace nbvgrasp

BENCHMARK_MAIN();
