// Physics benchmarks (docs/PERFORMANCE.md, "Physics").
//   BM_GraspExecute/<engine>: one full GraspExecutor run (IK, transit from the ready configuration,
//     approach, close, lift 10 cm, hold 1 s) of a top-down grasp 2 cm below the top of the tomato
//     soup can of data/scenes/simple_three.json (next to a cracker box and an apple). Backend
//     construction excluded. Target: at most 0.5 s wall (median) on ODE.
//   BM_SceneGenerate/<engine>/<kind>: one accepted scene from SceneGenerator (placement, settling,
//     occlusion test), a new seed per iteration; counters: attempts per accepted scene and the
//     rejection rate.
// Run with --benchmark_repetitions=N to get medians.

#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include "nbvgrasp/backends/register_backends.hpp"
#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/physics/grasp_executor.hpp"
#include "nbvgrasp/physics/physics_backend.hpp"
#include "nbvgrasp/physics/scene_generator.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp {
namespace {

struct Fixture {
  ObjectCatalog catalog;
  robot::PandaModel robot;
  sim::Scene scene;
  Fixture()
      : catalog(ObjectCatalog::load(default_data_dir() + "/objects/catalog.json")),
        robot(robot::PandaModel::load_default()) {
    backends::register_builtin_backends();
    scene = sim::load_scene(default_data_dir() + "/scenes/simple_three.json", catalog);
  }

  // simple_three with the robot at "ready" and the configuration's physics.
  sim::BackendSetup setup(const Config& config) const {
    sim::BackendSetup s;
    s.scene = &scene;
    s.catalog = &catalog;
    s.robot = &robot;
    s.physics = config.physics;
    s.initial_joints = robot.ready();
    return s;
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

void BM_GraspExecute(benchmark::State& state, const std::string& engine) {
  Fixture& f = fixture();
  const sim::Scene& scene = f.scene;
  const int target = scene.target_index;
  const Pose T_object = scene.objects[target].T_world_object;
  const ObjectInfo& info = f.catalog.get(scene.objects[target].id);
  Pose T_grasp = Pose::Identity();
  // Closing along world x: closing along y, the 20 cm palm would hit the cracker box.
  T_grasp.linear().col(0) = Eigen::Vector3d(0, 1, 0);
  T_grasp.linear().col(1) = Eigen::Vector3d(1, 0, 0);
  T_grasp.linear().col(2) = Eigen::Vector3d(0, 0, -1);
  T_grasp.translation() = T_object.translation();
  T_grasp.translation().z() += info.bbox_max.z() - 0.02;
  const Config config;
  const sim::GraspExecutor executor(f.robot, config.execution);
  const sim::BackendSetup setup = f.setup(config);
  int successes = 0;
  double sim_time = 0.0;
  for (auto _ : state) {
    state.PauseTiming();
    auto backend = sim::make_backend(engine, setup);
    state.ResumeTiming();
    const sim::GraspOutcome out = executor.execute(*backend, T_grasp, info.extents().x(), target);
    benchmark::DoNotOptimize(out);
    successes += out.success();
    sim_time += out.evidence.sim_time;
    if (!out.success()) state.SetLabel(std::string("not a success: ") + to_string(out.type));
  }
  state.counters["success_rate"] =
      benchmark::Counter(successes, benchmark::Counter::kAvgIterations);
  state.counters["sim_time_s"] = benchmark::Counter(sim_time, benchmark::Counter::kAvgIterations);
}

void BM_SceneGenerate(benchmark::State& state, const std::string& engine, const std::string& kind) {
  Fixture& f = fixture();
  sim::SceneGeneratorOptions o;
  o.kind = kind;
  o.backend = engine;
  const sim::SceneGenerator generator(f.catalog, Config(), o);
  std::uint64_t seed = 1000;
  int attempts = 0, scenes = 0;
  double settle = 0.0;
  for (auto _ : state) {
    const sim::GeneratedScene g = generator.generate(seed++);
    benchmark::DoNotOptimize(g);
    attempts += g.attempts;
    settle += g.settle_time;
    ++scenes;
  }
  state.counters["attempts"] = benchmark::Counter(attempts, benchmark::Counter::kAvgIterations);
  state.counters["rejection_rate"] =
      attempts > 0 ? 1.0 - static_cast<double>(scenes) / attempts : 0.0;
  state.counters["settle_sim_s"] = benchmark::Counter(settle, benchmark::Counter::kAvgIterations);
}

// Building the backend for data/scenes/simple_three.json (robot, table, three YCB trimeshes): the
// part of a trial's setup that BM_GraspExecute leaves out.
void BM_BackendConstruct(benchmark::State& state, const std::string& engine) {
  Fixture& f = fixture();
  const sim::BackendSetup setup = f.setup(Config());
  for (auto _ : state) benchmark::DoNotOptimize(sim::make_backend(engine, setup));
}

}  // namespace
}  // namespace nbvgrasp

int main(int argc, char** argv) {
  using nbvgrasp::BM_BackendConstruct;
  using nbvgrasp::BM_GraspExecute;
  using nbvgrasp::BM_SceneGenerate;
  benchmark::RegisterBenchmark("BM_BackendConstruct/ode", BM_BackendConstruct, std::string("ode"))
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
  benchmark::RegisterBenchmark("BM_GraspExecute/ode", BM_GraspExecute, std::string("ode"))
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime()
      ->Iterations(5);
  benchmark::RegisterBenchmark("BM_SceneGenerate/ode", BM_SceneGenerate, std::string("ode"),
                               std::string("packed"))
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime()
      ->Iterations(10);
  benchmark::RegisterBenchmark("BM_SceneGenerate/ode/pile", BM_SceneGenerate, std::string("ode"),
                               std::string("pile"))
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime()
      ->Iterations(10);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
