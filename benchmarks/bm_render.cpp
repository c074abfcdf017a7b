// Rendering cost of one 640 x 480 frame of a 6-object YCB scene
// (data/scenes/occluded_soup_can.json, about 98k triangles) from the initial view. Target:
// depth + instance <= 5 ms median, single thread.
#include <benchmark/benchmark.h>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/core/rng.hpp"
#include "nbvgrasp/sim/depth_noise.hpp"
#include "nbvgrasp/sim/rgbd_renderer.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace {

using namespace nbvgrasp;

struct Fixture {
  ObjectCatalog catalog = ObjectCatalog::load(default_data_dir() + "/objects/catalog.json");
  sim::Scene scene =
      sim::load_scene(default_data_dir() + "/scenes/occluded_soup_can.json", catalog);
  Config config;
  Pose view(double elevation_deg) const {
    return hemisphere_view(config.workspace.center(), config.planner.hemisphere_radius,
                           deg_to_rad(config.planner.initial_azimuth_deg),
                           deg_to_rad(elevation_deg));
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

// Renders into one reused frame, as the trial loop does.
void render(benchmark::State& state, sim::RenderChannels channels, double elevation_deg) {
  Fixture& f = fixture();
  const sim::RgbdRenderer renderer(f.scene, f.catalog);
  const Pose T = f.view(elevation_deg);
  const auto& cam = f.config.camera;
  sim::RgbdFrame frame;
  for (auto _ : state) {
    renderer.render(T, cam.intrinsics, cam.near, cam.far, frame, channels);
    benchmark::DoNotOptimize(frame.depth.data.data());
  }
  state.counters["triangles"] = static_cast<double>(renderer.num_triangles());
}

void BM_RenderDepthInstanceInitialView(benchmark::State& s) {
  render(s, sim::RenderChannels::kDepthInstance, 40.0);
}
void BM_RenderDepthInstanceTopView(benchmark::State& s) {
  render(s, sim::RenderChannels::kDepthInstance, 90.0);
}
void BM_RenderAllChannelsInitialView(benchmark::State& s) {
  render(s, sim::RenderChannels::kAll, 40.0);
}

// A new frame per call: the images' first-touch page faults are included.
void BM_RenderDepthInstanceInitialViewFreshFrame(benchmark::State& state) {
  Fixture& f = fixture();
  const sim::RgbdRenderer renderer(f.scene, f.catalog);
  const Pose T = f.view(40.0);
  const auto& cam = f.config.camera;
  for (auto _ : state) {
    sim::RgbdFrame frame =
        renderer.render(T, cam.intrinsics, cam.near, cam.far, sim::RenderChannels::kDepthInstance);
    benchmark::DoNotOptimize(frame.depth.data.data());
  }
}

void BM_RendererConstruction(benchmark::State& state) {
  Fixture& f = fixture();
  for (auto _ : state) {
    sim::RgbdRenderer renderer(f.scene, f.catalog);  // meshes already cached by the catalog
    benchmark::DoNotOptimize(&renderer);
  }
}

void noise(benchmark::State& state, const char* model) {
  Fixture& f = fixture();
  const sim::RgbdRenderer renderer(f.scene, f.catalog);
  const auto& cam = f.config.camera;
  const DepthImage clean = renderer
                               .render(f.view(40.0), cam.intrinsics, cam.near, cam.far,
                                       sim::RenderChannels::kDepthInstance)
                               .depth;
  Rng rng = make_rng(1, "bench");
  for (auto _ : state) {
    DepthImage d = clean;
    sim::apply_depth_noise(d, model, cam.intrinsics, rng);
    benchmark::DoNotOptimize(d.data.data());
  }
}
void BM_DepthNoiseDex(benchmark::State& s) { noise(s, "dex"); }
void BM_DepthNoiseStereo(benchmark::State& s) { noise(s, "stereo"); }

BENCHMARK(BM_RenderDepthInstanceInitialView)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_RenderDepthInstanceTopView)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_RenderAllChannelsInitialView)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_RenderDepthInstanceInitialViewFreshFrame)
    ->Unit(benchmark::kMillisecond)
    ->Repetitions(5)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_RendererConstruction)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DepthNoiseDex)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DepthNoiseStereo)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
