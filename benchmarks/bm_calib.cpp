// Calibration kernels: rendering one synthetic board view, ChArUco detection + PnP of one frame,
// and the Ceres refinement of a 15-frame recording (detection excluded).
#include <filesystem>

#include <benchmark/benchmark.h>

#include "nbvgrasp/calib/board_detection.hpp"
#include "nbvgrasp/calib/hand_eye.hpp"
#include "nbvgrasp/calib/synthetic.hpp"

namespace nbvgrasp::calib {
namespace {

const std::string& recording_dir() {
  static const std::string dir = [] {
    const auto d = std::filesystem::temp_directory_path() / "nbvgrasp_bm_calib";
    SyntheticOptions o;
    o.seed = 1;
    generate_synthetic_recording(o, d.string());
    return d.string();
  }();
  return dir;
}

Pose view() {
  Pose T_table_board = Pose::Identity();
  T_table_board.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  T_table_board.translation() = -T_table_board.linear() * Eigen::Vector3d(0.14, 0.1, 0);
  return hemisphere_view(Eigen::Vector3d::Zero(), 0.3, deg_to_rad(150), deg_to_rad(60)).inverse() *
         T_table_board;
}

void BM_RenderBoardView(benchmark::State& state) {
  const BoardSpec board = default_synthetic_board();
  RenderOptions ro;
  ro.supersampling = static_cast<int>(state.range(0));
  Rng rng = make_rng(1, "bm");
  const Pose T = view();
  for (auto _ : state)
    benchmark::DoNotOptimize(render_board_view(board, CameraModel{}, T, ro, rng));
}
BENCHMARK(BM_RenderBoardView)->Arg(1)->Arg(4)->Unit(benchmark::kMillisecond);

void BM_DetectCharuco(benchmark::State& state) {
  const BoardSpec board = default_synthetic_board();
  Rng rng = make_rng(1, "bm");
  const Image<std::uint8_t> img =
      render_board_view(board, CameraModel{}, view(), RenderOptions{}, rng);
  for (auto _ : state) benchmark::DoNotOptimize(detect_board(img, board));
}
BENCHMARK(BM_DetectCharuco)->Unit(benchmark::kMillisecond);

void BM_CalibrateDetectedFrames(benchmark::State& state) {
  const Recording rec = load_recording(recording_dir());
  const DetectionReport det = detect_recording(rec);
  for (auto _ : state) benchmark::DoNotOptimize(calibrate(det.observations, rec.camera));
}
BENCHMARK(BM_CalibrateDetectedFrames)->Unit(benchmark::kMillisecond);

void BM_ClosedFormPark(benchmark::State& state) {
  const Recording rec = load_recording(recording_dir());
  const DetectionReport det = detect_recording(rec);
  for (auto _ : state)
    benchmark::DoNotOptimize(initial_hand_eye(det.observations, rec.camera, HandEyeMethod::kPark));
}
BENCHMARK(BM_ClosedFormPark)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace nbvgrasp::calib

BENCHMARK_MAIN();
