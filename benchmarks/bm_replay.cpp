// Replay and serve (docs/REPLAY.md): replay throughput of a recorded sequence from disk at the
// default config (frames/s, single thread; a policy tick every 4th frame, the trial's 4 Hz frames
// at a 1 Hz policy), fusion-only throughput, and serve's latency per frame message (inline base64
// PNG depth + mask, a tick per message) with its median and 90th percentile as counters.

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <ostream>
#include <streambuf>

#include <nlohmann/json.hpp>

#include "../tests/replay_test_util.hpp"
#include "nbvgrasp/replay/image_codec.hpp"
#include "nbvgrasp/replay/pipeline.hpp"
#include "nbvgrasp/replay/serve.hpp"
#include "nbvgrasp/replay/session.hpp"

namespace nbvgrasp {
namespace {

constexpr int kFrames = 16;
constexpr int kTickEvery = 4;

const test::RenderedSequence& frames() {
  static const test::RenderedSequence seq = test::render_sequence(kFrames);
  return seq;
}

const std::vector<planning::ViewCandidate>& candidates() {
  static const auto c = replay::sample_candidates(Config(), true, NBVGRASP_TEST_DATA_DIR);
  return c;
}

// A recording of the rendered frames with the default config, written once per process.
const std::string& recording() {
  static const std::string dir = [] {
    std::string pattern = (std::filesystem::temp_directory_path() / "replay-bench-XXXXXX").string();
    if (!mkdtemp(pattern.data())) std::abort();
    replay::RecordingWriter writer(pattern);
    replay::RecordingMeta meta;
    meta.target_class = frames().target_class;
    meta.camera.intrinsics = frames().intrinsics;
    meta.candidate_source = replay::CandidateSource::kList;
    meta.candidates = candidates();
    writer.write_meta(meta, Config());
    for (int i = 0; i < kFrames; ++i)
      writer.write_frame(i, frames().frames[static_cast<std::size_t>(i)].observation,
                         frames().frames[static_cast<std::size_t>(i)].detections,
                         i % kTickEvery == 0);
    return pattern;
  }();
  return dir;
}

struct NullBuffer : std::streambuf {
  int overflow(int c) override { return c; }
};

void BM_ReplayRecording(benchmark::State& state) {
  const replay::Sequence seq = replay::load_sequence(recording());
  const replay::SessionSetup setup = replay::setup_for(seq, load_config(seq.meta.config_path), "",
                                                       std::nullopt, NBVGRASP_TEST_DATA_DIR);
  NullBuffer null;
  std::ostream sink(&null);
  for (auto _ : state) {
    const replay::Sequence s = replay::load_sequence(recording());
    const replay::ReplaySummary summary =
        replay::run_replay(s, setup, replay::ReplayOptions(), sink);
    benchmark::DoNotOptimize(summary.frames);
  }
  state.SetItemsProcessed(state.iterations() * kFrames);
  state.counters["frames_per_s"] = benchmark::Counter(
      static_cast<double>(state.iterations() * kFrames), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ReplayRecording)->Unit(benchmark::kMillisecond)->MinTime(2.0);

void BM_ReplayFuseOnly(benchmark::State& state) {
  replay::SessionSetup setup;
  setup.target_class = frames().target_class;
  setup.candidates = candidates();
  replay::Session session(setup);
  std::size_t i = 0;
  for (auto _ : state) {
    const replay::StepResult step = session.process(frames().frames[i++ % kFrames], false);
    benchmark::DoNotOptimize(step.map.tsdf_hash);
  }
  state.counters["frames_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_ReplayFuseOnly)->Unit(benchmark::kMillisecond);

std::string frame_line(const replay::LoadedFrame& f, int id) {
  const Eigen::Vector4d q = quat_xyzw(f.observation.T_world_camera);
  const Eigen::Vector3d p = f.observation.T_world_camera.translation();
  nlohmann::json m;
  m["type"] = "frame";
  m["id"] = id;
  m["depth"] = {
      {"png_base64", replay::encode_base64(replay::encode_depth_png(f.observation.depth, 1000.0))}};
  m["T_base_camera"] = {{"position", {p.x(), p.y(), p.z()}},
                        {"quaternion", {q[0], q[1], q[2], q[3]}}};
  nlohmann::json dets = nlohmann::json::array();
  for (const auto& d : f.detections)
    if (d.class_name != "table")
      dets.push_back(
          {{"class", d.class_name},
           {"confidence", d.confidence},
           {"mask", {{"png_base64", replay::encode_base64(replay::encode_mask_png(d.mask))}}}});
  m["detections"] = dets;
  return m.dump();
}

// One message = decode + fuse + tick (grasp detection, eq. 6, stability, IG over the candidates).
// Sessions are restarted every 8 messages (untimed) so that every timed tick plans: a session past
// the view budget answers without computing gains.
void BM_ServeFrameLatency(benchmark::State& state) {
  std::vector<std::string> lines;
  for (int i = 0; i < kFrames; ++i)
    lines.push_back(frame_line(frames().frames[static_cast<std::size_t>(i)], i));
  replay::ServeOptions options;
  options.setup.target_class = frames().target_class;
  options.setup.candidates = candidates();
  options.intrinsics = frames().intrinsics;
  auto serve = std::make_unique<replay::ServeSession>(options);
  std::vector<double> ms;
  std::size_t i = 0;
  for (auto _ : state) {
    if (i % 8 == 0 && i > 0) {
      state.PauseTiming();
      serve = std::make_unique<replay::ServeSession>(options);
      state.ResumeTiming();
    }
    const auto start = std::chrono::steady_clock::now();
    const std::string reply = serve->handle_line(lines[i++ % lines.size()]);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                     .count());
    benchmark::DoNotOptimize(reply.data());
  }
  if (serve->errors() > 0) state.SkipWithError("serve answered an error");
  std::sort(ms.begin(), ms.end());
  state.counters["median_ms"] = ms[ms.size() / 2];
  state.counters["p90_ms"] = ms[ms.size() * 9 / 10];
  state.counters["max_ms"] = ms.back();
}
BENCHMARK(BM_ServeFrameLatency)->Unit(benchmark::kMillisecond)->MinTime(3.0);

}  // namespace
}  // namespace nbvgrasp

BENCHMARK_MAIN();
