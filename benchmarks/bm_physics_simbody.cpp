// BM_GraspExecute/<engine>/<scene>: one GraspExecutor run (transit to the pregrasp, approach,
// close, lift, hold) from the ready configuration, backend construction included. Target:
// Simbody at most 2 s wall (median); ODE runs the same grasps for the ratio (docs/PERFORMANCE.md).
//   box:  a 5 cm cube of 0.3 kg alone, top-down grasp (as the shared backend suite)
//   can:  the tomato soup can of data/scenes/simple_three.json next to a cracker box and an apple,
//         top-down grasp 2 cm below its top, closing along world x

#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include "../tests/test_shapes.hpp"
#include "nbvgrasp/backends/register_backends.hpp"
#include "nbvgrasp/backends/simbody_backend.hpp"
#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/physics/grasp_executor.hpp"
#include "nbvgrasp/physics/physics_backend.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp {
namespace {

struct Fixture {
  ObjectCatalog catalog;
  robot::PandaModel robot;
  sim::Scene box_scene, can_scene;
  Fixture()
      : catalog(ObjectCatalog::load(default_data_dir() + "/objects/catalog.json")),
        robot(robot::PandaModel::load_default()) {
    backends::register_builtin_backends();
    ObjectInfo info;
    info.id = info.class_name = "box5";
    info.mass = 0.3;
    const double i = 0.3 / 12.0 * 2 * 0.05 * 0.05;
    info.inertia = Eigen::Vector3d::Constant(i).asDiagonal();
    info.bbox_min = Eigen::Vector3d::Constant(-0.025);
    info.bbox_max = Eigen::Vector3d::Constant(0.025);
    info.volume = 0.05 * 0.05 * 0.05;
    info.graspable = true;
    catalog.add(info);
    const TriangleMesh box = test::make_box(Eigen::Vector3d::Constant(0.05));
    catalog.set_meshes("box5", box, box);
    box_scene.name = "box";
    Pose T = Pose::Identity();
    T.translation() = Eigen::Vector3d(0.5, 0.0, 0.025);
    box_scene.objects.push_back({"box5", T});
    box_scene.target_index = 0;
    box_scene.target_class = "box5";
    can_scene = sim::load_scene(default_data_dir() + "/scenes/simple_three.json", catalog);
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

// Closing along world y (box) or x (can: closing along y, the 20 cm palm would hit the cracker
// box).
Pose top_down(const Eigen::Vector3d& p, bool close_along_x = false) {
  Pose T = Pose::Identity();
  T.linear().col(0) = close_along_x ? Eigen::Vector3d(0, 1, 0) : Eigen::Vector3d(-1, 0, 0);
  T.linear().col(1) = close_along_x ? Eigen::Vector3d(1, 0, 0) : Eigen::Vector3d(0, 1, 0);
  T.linear().col(2) = Eigen::Vector3d(0, 0, -1);
  T.translation() = p;
  return T;
}

void BM_GraspExecute(benchmark::State& state, const std::string& engine, bool can) {
  Fixture& f = fixture();
  const sim::Scene& scene = can ? f.can_scene : f.box_scene;
  const int target = scene.target_index;
  const Pose target_pose = scene.objects[target].T_world_object;
  const ObjectInfo& info = f.catalog.get(scene.objects[target].id);
  const double top = target_pose.translation().z() + info.bbox_max.z();
  const Eigen::Vector3d p(target_pose.translation().x(), target_pose.translation().y(),
                          can ? top - 0.02 : target_pose.translation().z());
  const double width = can ? info.extents().x() : 0.05;
  const Config config;
  const sim::GraspExecutor executor(f.robot, config.execution);
  int successes = 0;
  double steps = 0.0, realizations = 0.0, sim_time = 0.0;
  for (auto _ : state) {
    sim::BackendSetup setup;
    setup.scene = &scene;
    setup.catalog = &f.catalog;
    setup.robot = &f.robot;
    setup.physics = config.physics;
    setup.initial_joints = f.robot.ready();
    auto backend = sim::make_backend(engine, setup);
    const sim::GraspOutcome out = executor.execute(*backend, top_down(p, can), width, target);
    successes += out.success() ? 1 : 0;
    sim_time += backend->time();
    if (engine == "simbody") {
      const backends::SimbodyStatistics st = backends::simbody_statistics(*backend);
      steps += static_cast<double>(st.steps_taken);
      realizations += static_cast<double>(st.realizations);
    }
    benchmark::DoNotOptimize(out);
  }
  state.counters["success_rate"] =
      benchmark::Counter(successes, benchmark::Counter::kAvgIterations);
  state.counters["sim_time_s"] = benchmark::Counter(sim_time, benchmark::Counter::kAvgIterations);
  if (engine == "simbody") {
    // Integrator work: CPodes steps and force evaluations (each one tracks every contact pair).
    state.counters["steps"] = benchmark::Counter(steps, benchmark::Counter::kAvgIterations);
    state.counters["realizations"] =
        benchmark::Counter(realizations, benchmark::Counter::kAvgIterations);
  }
}

BENCHMARK_CAPTURE(BM_GraspExecute, simbody / box, std::string("simbody"), false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_GraspExecute, ode / box, std::string("ode"), false)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_GraspExecute, simbody / can, std::string("simbody"), true)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_GraspExecute, ode / can, std::string("ode"), true)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace nbvgrasp

BENCHMARK_MAIN();
