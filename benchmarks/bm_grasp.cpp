// Grasp detection: the analytic `antipodal` detector on the 40^3 TSDF of a 6-object YCB
// scene (data/scenes/occluded_soup_can.json: cracker box, soup can, sugar box, mustard bottle,
// apple, lemon) rendered by sim::RgbdRenderer from 3 views (the initial view plus two more).
// Target: <= 30 ms median, single threaded. Arg = number of views integrated (3 = the target's
// setting; 6 maps more surface).
//
// The `vgn` detector (VGN's network on LibTorch, one thread, plus its post-processing) on the same
// map: BM_VgnDetect is the whole detect(), BM_VgnForward the network alone, BM_VgnPostprocess
// process() + select() + the grasp frame. Weights: $NBVGRASP_VGN_MODEL, else the random-weight test
// fixture (the timing does not depend on the values).
//
// Run: build/benchmarks/bm_grasp --benchmark_repetitions=10 --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/grasp/antipodal_detector.hpp"
#include "nbvgrasp/grasp/grasp_detector.hpp"
#include "nbvgrasp/grasp/grasp_filter.hpp"
#include "nbvgrasp/grasp/vgn_detector.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"
#include "nbvgrasp/sim/rgbd_renderer.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp {
namespace {

// Views on the R_s = 0.45 m hemisphere: the paper's initial view first, then views around the
// scene.
std::vector<Pose> views(const Config& config, int count) {
  const Eigen::Vector3d c = config.workspace.center();
  const double r = config.planner.hemisphere_radius;
  const double az_el_deg[][2] = {{180, 40}, {120, 60}, {240, 60}, {0, 90}, {300, 45}, {30, 45}};
  std::vector<Pose> out;
  for (int i = 0; i < count && i < 6; ++i)
    out.push_back(hemisphere_view(c, r, deg_to_rad(az_el_deg[i][0]), deg_to_rad(az_el_deg[i][1])));
  return out;
}

std::unique_ptr<perception::TsdfVolume> ycb_map(int num_views) {
  const Config config;
  const ObjectCatalog catalog = ObjectCatalog::load(default_data_dir() + "/objects/catalog.json");
  const sim::Scene scene =
      sim::load_scene(default_data_dir() + "/scenes/occluded_soup_can.json", catalog);
  const sim::RgbdRenderer renderer(scene, catalog);
  auto tsdf = std::make_unique<perception::TsdfVolume>(config);
  for (const Pose& T : views(config, num_views)) {
    const sim::RgbdFrame f =
        renderer.render(T, config.camera.intrinsics, config.camera.near, config.camera.far,
                        sim::RenderChannels::kDepthInstance);
    tsdf->integrate(f.depth, f.intrinsics, T, config.tsdf.max_depth);
  }
  return tsdf;
}

void BM_DetectGrasps(benchmark::State& state) {
  const auto tsdf = ycb_map(static_cast<int>(state.range(0)));
  grasp::AntipodalDetector detector{GraspConfig()};
  std::size_t grasps = 0;
  for (auto _ : state) {
    const auto out = detector.detect(*tsdf);
    grasps = out.size();
    benchmark::DoNotOptimize(out.data());
  }
  const auto& s = detector.last_stats();
  state.counters["grasps"] = static_cast<double>(grasps);
  state.counters["surface_points"] = static_cast<double>(s.surface_points);
  state.counters["candidates"] = static_cast<double>(s.candidates);
  state.counters["scored"] = static_cast<double>(s.scored);
  state.counters["hand_checks"] = static_cast<double>(s.collision_checked);
}
BENCHMARK(BM_DetectGrasps)->Arg(3)->Arg(6)->Unit(benchmark::kMillisecond);

// The `learned` detector as trials make it (the shipped model): candidates, features, one batch
// prediction, NMS and the descent check.
std::unique_ptr<grasp::GraspDetector> learned_detector() {
  grasp::register_builtin_grasp_detectors();
  GraspConfig config;
  config.detector = "learned";
  return grasp::make_grasp_detector("learned", config);
}

void BM_LearnedDetect(benchmark::State& state) {
  const auto tsdf = ycb_map(static_cast<int>(state.range(0)));
  auto detector = learned_detector();
  std::size_t grasps = 0;
  for (auto _ : state) {
    const auto out = detector->detect(*tsdf);
    grasps = out.size();
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["grasps"] = static_cast<double>(grasps);
}
BENCHMARK(BM_LearnedDetect)->Arg(3)->Arg(6)->Unit(benchmark::kMillisecond);

// What the loop pays per tick: detect_in() on the target's box (here the soup can's world box; a
// trial's B_t is that box once the target is seen), evaluating only the candidates near it.
void BM_LearnedDetectTarget(benchmark::State& state) {
  const auto tsdf = ycb_map(static_cast<int>(state.range(0)));
  const ObjectCatalog catalog = ObjectCatalog::load(default_data_dir() + "/objects/catalog.json");
  const sim::Scene scene =
      sim::load_scene(default_data_dir() + "/scenes/occluded_soup_can.json", catalog);
  Aabb region;
  for (const sim::SceneObject& o : scene.objects)
    if (o.id == "005_tomato_soup_can")
      for (const Eigen::Vector3d& v : catalog.collision_mesh(o.id).vertices)
        region.extend(o.T_world_object * v);
  auto detector = learned_detector();
  std::size_t grasps = 0;
  for (auto _ : state) {
    const auto out = detector->detect_in(*tsdf, region);
    grasps = out.size();
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["grasps"] = static_cast<double>(grasps);
}
BENCHMARK(BM_LearnedDetectTarget)->Arg(3)->Arg(6)->Unit(benchmark::kMillisecond);

// Filter (eq. 6) and stability window over one view's output: negligible next to detection.
void BM_FilterAndStability(benchmark::State& state) {
  const auto tsdf = ycb_map(3);
  grasp::AntipodalDetector detector{GraspConfig()};
  const auto grasps = detector.detect(*tsdf);
  const GraspConfig gc;
  const grasp::GraspFilter filter(gc);
  grasp::StabilityWindow window(gc, tsdf->grid().voxel_size());
  const Aabb box = tsdf->grid().bounds();
  for (auto _ : state) {
    const auto kept = filter.filter(grasps, box);
    benchmark::DoNotOptimize(window.update(kept));
  }
  state.counters["grasps"] = static_cast<double>(grasps.size());
}
BENCHMARK(BM_FilterAndStability)->Unit(benchmark::kMicrosecond);

grasp::VgnOptions vgn_options() {
  grasp::VgnOptions o;
  const char* model = std::getenv("NBVGRASP_VGN_MODEL");
  o.model_path = model ? model : NBVGRASP_VGN_FIXTURE_DIR "/weights.pt";
  o.quality_threshold = GraspConfig().quality_threshold;
  o.num_threads = 1;
  return o;
}

void BM_VgnDetect(benchmark::State& state) {
  if (!grasp::vgn_available()) return state.SkipWithError("built without LibTorch");
  const auto tsdf = ycb_map(3);
  grasp::VgnDetector detector(vgn_options());
  std::size_t grasps = 0;
  for (auto _ : state) {
    const auto out = detector.detect(*tsdf);
    grasps = out.size();
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["grasps"] = static_cast<double>(grasps);
}
BENCHMARK(BM_VgnDetect)->Unit(benchmark::kMillisecond);

void BM_VgnForward(benchmark::State& state) {
  if (!grasp::vgn_available()) return state.SkipWithError("built without LibTorch");
  const auto tsdf = ycb_map(3);
  const grasp::VgnOptions options = vgn_options();
  const grasp::VgnNetwork net(options.model_path, options.num_threads);
  const std::vector<float> grid = tsdf->vgn_grid();
  for (auto _ : state) {
    const auto out = net.forward(grid);
    benchmark::DoNotOptimize(out.quality.data());
  }
}
BENCHMARK(BM_VgnForward)->Unit(benchmark::kMillisecond);

void BM_VgnPostprocess(benchmark::State& state) {
  if (!grasp::vgn_available()) return state.SkipWithError("built without LibTorch");
  const auto tsdf = ycb_map(3);
  const grasp::VgnOptions options = vgn_options();
  const std::vector<float> grid = tsdf->vgn_grid();
  const grasp::VgnVolumes raw = grasp::VgnNetwork(options.model_path, 1).forward(grid);
  for (auto _ : state) {
    std::vector<grasp::Grasp> grasps;
    for (const auto& g : grasp::vgn_select(grasp::vgn_process(grid, raw, options), options))
      grasps.push_back(grasp::vgn_to_grasp(g, tsdf->grid(), options));
    benchmark::DoNotOptimize(grasps.data());
  }
}
BENCHMARK(BM_VgnPostprocess)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace nbvgrasp

BENCHMARK_MAIN();
