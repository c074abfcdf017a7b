// The learned grasp quality (grasp::GraspQualityModel): predict_batch as the detector calls it once
// per tick, on 500-3000 candidates of 30 features, one thread. The model is trained in the set-up
// with the default TrainOptions (300 rounds, depth 6) on 5000 synthetic rows whose label is a
// non-linear function of the features, so the trees are as deep as on real data.
// Target: < 5 ms for 2000 rows on one core.
//
// Run: build/benchmarks/bm_grasp_model --benchmark_repetitions=10
// --benchmark_report_aggregates_only=true

#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "nbvgrasp/grasp/grasp_dataset.hpp"
#include "nbvgrasp/grasp/grasp_quality_model.hpp"

namespace nbvgrasp {
namespace {

constexpr int kFeatures = 30;

grasp::GraspDataset synthetic(std::size_t rows, std::uint32_t seed) {
  grasp::GraspDataset d;
  for (int k = 0; k < kFeatures; ++k) d.feature_names.push_back("f" + std::to_string(k));
  std::mt19937 rng(seed);
  std::normal_distribution<float> n01;
  for (std::size_t i = 0; i < rows; ++i) {
    float f[kFeatures];
    for (float& v : f) v = n01(rng);
    const float s =
        f[0] * f[1] + std::sin(3.0f * f[2]) + 0.5f * f[3] * f[3] - 0.5f + 0.3f * n01(rng);
    if (i % 7 == 0) f[4] = std::numeric_limits<float>::quiet_NaN();
    d.features.insert(d.features.end(), f, f + kFeatures);
    d.labels.push_back(s > 0 ? 1 : 0);
    d.groups.push_back("s" + std::to_string(i / 50));
    d.engines.push_back("ode");
    d.candidates.push_back(static_cast<int>(i % 50));
    d.analytic_quality.push_back(0.5);
    d.outcomes.push_back(s > 0 ? "success" : "slipped");
  }
  return d;
}

const grasp::GraspQualityModel& model() {
  static const std::unique_ptr<grasp::GraspQualityModel> m = [] {
    const std::string path =
        (std::filesystem::temp_directory_path() / "nbvgrasp_bm_grasp_model.json").string();
    grasp::train_grasp_quality_model(synthetic(5000, 1), grasp::TrainOptions{}, path);
    return std::make_unique<grasp::GraspQualityModel>(grasp::GraspQualityModel::load(path));
  }();
  return *m;
}

void BM_GraspQualityPredictBatch(benchmark::State& state) {
  const std::size_t rows = static_cast<std::size_t>(state.range(0));
  const grasp::GraspQualityModel& m = model();
  const grasp::GraspDataset d = synthetic(rows, 2);
  for (auto _ : state) {
    std::vector<double> p = m.predict_batch(d.features, rows);
    benchmark::DoNotOptimize(p.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * rows));
}
BENCHMARK(BM_GraspQualityPredictBatch)
    ->Arg(500)
    ->Arg(2000)
    ->Arg(3000)
    ->Unit(benchmark::kMillisecond);

// XGBoost's own in-place prediction (nthread = 1) on the same rows: the reference.
void BM_GraspQualityPredictXGBoost(benchmark::State& state) {
  const std::size_t rows = static_cast<std::size_t>(state.range(0));
  const grasp::GraspQualityModel& m = model();
  const grasp::GraspDataset d = synthetic(rows, 2);
  for (auto _ : state) {
    std::vector<double> p = m.predict_batch_xgboost(d.features.data(), rows);
    benchmark::DoNotOptimize(p.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * rows));
}
BENCHMARK(BM_GraspQualityPredictXGBoost)
    ->Arg(500)
    ->Arg(2000)
    ->Arg(3000)
    ->Unit(benchmark::kMillisecond);

void BM_GraspQualityPredictOne(benchmark::State& state) {
  const grasp::GraspQualityModel& m = model();
  const grasp::GraspDataset d = synthetic(1, 3);
  for (auto _ : state) benchmark::DoNotOptimize(m.predict(d.features));
}
BENCHMARK(BM_GraspQualityPredictOne)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace nbvgrasp

BENCHMARK_MAIN();
