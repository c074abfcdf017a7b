// Reconstruction metrics of maps against the ground truth: hand-built maps with known answers, and
// maps integrated from analytic depth images (ray-sphere intersection, no renderer).
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/eval/ground_truth.hpp"
#include "nbvgrasp/eval/reconstruction_metrics.hpp"
#include "nbvgrasp/perception/observation.hpp"
#include "nbvgrasp/perception/semantic_grid.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"
#include "test_shapes.hpp"

namespace nbvgrasp::eval {
namespace {

constexpr double kTrunc = 0.03;
const Eigen::Vector3d kCentre(0.5, 0.0, 0.1);

GridSpec workspace() { return GridSpec(Eigen::Vector3d(0.35, -0.15, -0.05), 0.3, 40); }

struct Sphere {
  Eigen::Vector3d c;
  double r;
};

// Two floating spheres (no table): the target (object 0) at the centre, a neighbour beside it.
struct TwoSpheres {
  std::vector<Sphere> spheres = {{kCentre, 0.05}, {kCentre + Eigen::Vector3d(0.0, 0.1, 0.0), 0.03}};
  TriangleMesh mesh0 = test::make_sphere(0.05, 32, 64);
  TriangleMesh mesh1 = test::make_sphere(0.03, 24, 48);
  GroundTruthVolume gt;
  TwoSpheres() {
    Pose T0 = Pose::Identity(), T1 = Pose::Identity();
    T0.translation() = spheres[0].c;
    T1.translation() = spheres[1].c;
    gt = compute_ground_truth(SceneGeometry({{&mesh0, T0}, {&mesh1, T1}}, false), workspace());
  }
};

// Depth along the optical axis of the nearest sphere per pixel (0 = no return).
DepthImage render_depth(const std::vector<Sphere>& spheres, const PinholeIntrinsics& K,
                        const Pose& T_world_camera, Image<std::uint8_t>* target_mask = nullptr) {
  DepthImage depth(K.width, K.height, 0.0f);
  if (target_mask) *target_mask = Image<std::uint8_t>(K.width, K.height, 0);
  const Eigen::Vector3d eye = T_world_camera.translation();
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      // Camera-frame ray with z = 1: its parameter t is the depth.
      const Eigen::Vector3d d = T_world_camera.linear() * K.ray(u, v);
      double best = 0.0;
      std::size_t hit = 0;
      for (std::size_t s = 0; s < spheres.size(); ++s) {
        const Eigen::Vector3d oc = eye - spheres[s].c;
        const double a = d.squaredNorm(), b = 2.0 * oc.dot(d),
                     c = oc.squaredNorm() - spheres[s].r * spheres[s].r;
        const double disc = b * b - 4 * a * c;
        if (disc < 0) continue;
        const double t = (-b - std::sqrt(disc)) / (2 * a);
        if (t > 0 && (best == 0.0 || t < best)) {
          best = t;
          hit = s;
        }
      }
      depth.at(u, v) = static_cast<float>(best);
      if (target_mask && best > 0.0 && hit == 0) target_mask->at(u, v) = 1;
    }
  return depth;
}

PinholeIntrinsics small_camera() { return PinholeIntrinsics{}.scaled(0.5); }

// Directions spread over the whole sphere (Fibonacci), cameras at 0.45 m looking at the centre.
std::vector<Pose> views_all_around(int count) {
  std::vector<Pose> poses;
  for (int i = 0; i < count; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / count;
    const double phi = i * M_PI * (3.0 - std::sqrt(5.0));
    const Eigen::Vector3d dir(std::sqrt(1 - z * z) * std::cos(phi),
                              std::sqrt(1 - z * z) * std::sin(phi), z);
    poses.push_back(look_at(kCentre + 0.45 * dir, kCentre, Eigen::Vector3d::UnitZ()));
  }
  return poses;
}

perception::TsdfVolume integrate(const std::vector<Sphere>& spheres,
                                 const std::vector<Pose>& views) {
  perception::TsdfVolume tsdf(workspace(), kTrunc);
  const PinholeIntrinsics K = small_camera();
  for (const Pose& T : views) tsdf.integrate(render_depth(spheres, K, T), K, T);
  return tsdf;
}

// A map equal to the truth (tsdf = gt sdf / truncation), observed where `observe` says so.
struct ArrayMap {
  std::vector<float> tsdf, weights;
  std::vector<std::int32_t> labels;
  MapArrays view() const {
    MapArrays m;
    m.tsdf = &tsdf;
    m.weights = &weights;
    m.truncation = kTrunc;
    m.labels = labels.empty() ? nullptr : &labels;
    return m;
  }
};

template <class Observe>
ArrayMap perfect_map(const GroundTruthVolume& gt, Observe observe, double offset = 0.0) {
  ArrayMap m;
  const std::size_t n = gt.grid().voxel_count();
  m.tsdf.resize(n);
  m.weights.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    m.tsdf[i] = static_cast<float>(std::clamp((gt.sdf_values()[i] + offset) / kTrunc, -1.0, 1.0));
    m.weights[i] = observe(i) ? 1.0f : 0.0f;
  }
  return m;
}

TEST(ReconstructionMetrics, PerfectMapHasFullCoverageNoErrorAndUnitIou) {
  const TwoSpheres s;
  const ArrayMap map = perfect_map(s.gt, [](std::size_t) { return true; });
  const ReconstructionMetrics m = evaluate_reconstruction(s.gt, 0, map.view());
  EXPECT_EQ(m.target_surface_observed, m.target_surface_voxels);
  EXPECT_GT(m.target_surface_voxels, 300);
  EXPECT_DOUBLE_EQ(m.target_coverage, 1.0);
  EXPECT_DOUBLE_EQ(m.scene_coverage, 1.0);
  EXPECT_LT(m.tsdf_rmse_voxels, 1e-5);
  EXPECT_DOUBLE_EQ(m.occupancy_iou, 1.0);
  EXPECT_EQ(m.observed_voxels, static_cast<std::int64_t>(s.gt.grid().voxel_count()));
  // Free space beyond the band (map and truth both clamped) is not part of the TSDF error.
  EXPECT_LT(m.tsdf_error_voxels, m.observed_voxels / 4);
}

TEST(ReconstructionMetrics, TsdfOffsetGivesRmseOfTheOffset) {
  const TwoSpheres s;
  const double h = s.gt.grid().voxel_size();
  const double offset = 0.5 * h;
  // Observed only where neither the map nor the truth is clamped, so every error is exactly the
  // offset.
  const ArrayMap map = perfect_map(
      s.gt, [&](std::size_t i) { return std::abs(s.gt.sdf_values()[i]) < kTrunc - offset; },
      offset);
  const ReconstructionMetrics m = evaluate_reconstruction(s.gt, 0, map.view());
  EXPECT_GT(m.tsdf_error_voxels, 1000);
  EXPECT_NEAR(m.tsdf_rmse_voxels, 0.5, 1e-5);
  EXPECT_NEAR(m.tsdf_mean_abs_voxels, 0.5, 1e-5);
}

TEST(ReconstructionMetrics, HalfObservedMapHasIouOfTheObservedShare) {
  const TwoSpheres s;
  const GridSpec& g = s.gt.grid();
  auto left = [&](std::size_t i) { return g.unlinear(i).x() < g.resolution() / 2; };
  const ArrayMap map = perfect_map(s.gt, left);
  std::int64_t occupied = 0, occupied_left = 0;
  for (std::size_t i = 0; i < g.voxel_count(); ++i)
    if (s.gt.labels()[i] != 0) {
      ++occupied;
      if (left(i)) ++occupied_left;
    }
  const ReconstructionMetrics m = evaluate_reconstruction(s.gt, 0, map.view());
  EXPECT_NEAR(m.occupancy_iou, static_cast<double>(occupied_left) / occupied, 1e-12);
  EXPECT_NEAR(m.occupancy_iou, 0.5, 0.05);
  EXPECT_DOUBLE_EQ(m.observed_occupancy_iou, 1.0);
  EXPECT_NEAR(m.target_coverage, 0.5, 0.05);
}

TEST(ReconstructionMetrics, MapFromAllAroundCoversMoreThan95Percent) {
  const TwoSpheres s;
  const perception::TsdfVolume tsdf = integrate(s.spheres, views_all_around(20));
  const ReconstructionMetrics m = evaluate_reconstruction(s.gt, 0, tsdf);
  EXPECT_GT(m.target_coverage, 0.95);
  // Projective distances overestimate the true distance off the surface normal; still under a
  // voxel.
  EXPECT_LT(m.tsdf_rmse_voxels, 1.0);
}

TEST(ReconstructionMetrics, MapFromOneSideCoversAboutHalf) {
  const TwoSpheres s;
  const perception::TsdfVolume tsdf =
      integrate(s.spheres, {look_at(kCentre + Eigen::Vector3d(-0.45, 0, 0), kCentre)});
  const ReconstructionMetrics m = evaluate_reconstruction(s.gt, 0, tsdf);
  EXPECT_GT(m.target_coverage, 0.35);
  EXPECT_LT(m.target_coverage, 0.65);
}

// Labels on every target surface voxel plus a false positive on the neighbour: precision drops by
// the false share, recall stays 1, and B_t still contains the target's box (it grew toward the
// neighbour).
TEST(ReconstructionMetrics, FalsePositiveLabelsLowerPrecisionOnly) {
  const TwoSpheres s;
  ArrayMap map = perfect_map(s.gt, [](std::size_t) { return true; });
  map.labels.assign(s.gt.grid().voxel_count(), 0);
  for (const std::uint32_t i : s.gt.surface_voxels(0)) map.labels[i] = 1;
  // The neighbour's surface voxels more than one voxel away from the target's.
  const GridSpec& g = s.gt.grid();
  int false_positives = 0;
  for (const std::uint32_t i : s.gt.surface_voxels(1)) {
    if ((g.voxel_center(g.unlinear(i)) - s.spheres[0].c).norm() <
        s.spheres[0].r + 3 * g.voxel_size())
      continue;
    if (false_positives == 40) break;
    map.labels[i] = 1;
    ++false_positives;
  }
  ASSERT_EQ(false_positives, 40);
  const ReconstructionMetrics m = evaluate_reconstruction(s.gt, 0, map.view());
  const double n = static_cast<double>(s.gt.surface_voxels(0).size());
  EXPECT_EQ(m.labelled_voxels, static_cast<std::int64_t>(n) + 40);
  EXPECT_NEAR(m.semantic_precision, n / (n + 40), 1e-12);
  EXPECT_DOUBLE_EQ(m.semantic_recall, 1.0);
  EXPECT_TRUE(m.box_contains_target);
  EXPECT_LT(m.box_iou, 1.0);
}

TEST(ReconstructionMetrics, LabelsOneVoxelOffAreTolerated) {
  const TwoSpheres s;
  const GridSpec& g = s.gt.grid();
  auto shifted = [&](int dx) {
    ArrayMap map = perfect_map(s.gt, [](std::size_t) { return true; });
    map.labels.assign(g.voxel_count(), 0);
    for (const std::uint32_t i : s.gt.surface_voxels(0))
      map.labels[g.linear(g.unlinear(i) + VoxelIndex(dx, 0, 0))] = 1;
    return evaluate_reconstruction(s.gt, 0, map.view());
  };
  const ReconstructionMetrics one = shifted(1);
  EXPECT_DOUBLE_EQ(one.semantic_precision, 1.0);
  EXPECT_DOUBLE_EQ(one.semantic_recall, 1.0);
  EXPECT_FALSE(one.box_contains_target);
  EXPECT_TRUE(one.box_contains_target_within_voxel);
  // Three voxels off, the shell beyond the sphere's dilated surface is a false positive.
  const ReconstructionMetrics three = shifted(3);
  EXPECT_LT(three.semantic_precision, 0.9);
  EXPECT_LT(three.semantic_recall, 0.9);
}

TEST(ReconstructionMetrics, HalfLabelledTargetHasHalfRecallAndABoxTooSmall) {
  const TwoSpheres s;
  const GridSpec& g = s.gt.grid();
  ArrayMap map = perfect_map(s.gt, [](std::size_t) { return true; });
  map.labels.assign(g.voxel_count(), 0);
  for (const std::uint32_t i : s.gt.surface_voxels(0))
    if (g.voxel_center(g.unlinear(i)).x() < s.spheres[0].c.x()) map.labels[i] = 1;
  const ReconstructionMetrics m = evaluate_reconstruction(s.gt, 0, map.view());
  EXPECT_DOUBLE_EQ(m.semantic_precision, 1.0);
  EXPECT_NEAR(m.semantic_recall, 0.5, 0.1);
  EXPECT_FALSE(m.box_contains_target);
  EXPECT_FALSE(m.box_contains_target_within_voxel);
  EXPECT_NEAR(m.box_iou, 0.5, 0.1);
}

TEST(ReconstructionMetrics, TargetLabelSelectsTheTargetClass) {
  const TwoSpheres s;
  ArrayMap map = perfect_map(s.gt, [](std::size_t) { return true; });
  map.labels.assign(s.gt.grid().voxel_count(), 0);
  for (const std::uint32_t i : s.gt.surface_voxels(0)) map.labels[i] = 2;
  for (const std::uint32_t i : s.gt.surface_voxels(1)) map.labels[i] = 1;
  MapArrays view = map.view();
  view.target_label = 2;
  const ReconstructionMetrics m = evaluate_reconstruction(s.gt, 0, view);
  EXPECT_EQ(m.labelled_voxels, static_cast<std::int64_t>(s.gt.surface_voxels(0).size()));
  EXPECT_DOUBLE_EQ(m.semantic_precision, 1.0);
  view.target_label = 0;  // every label: the neighbour's voxels become false positives
  EXPECT_LT(evaluate_reconstruction(s.gt, 0, view).semantic_precision, 0.9);
}

// The perception maps through the overload: S_t from SemanticGrid (eq. 1 from target masks), B_t
// equal to the grid's own box of the class, and near-complete semantic recall from all around.
TEST(ReconstructionMetrics, PerceptionMapsFromAllAround) {
  const TwoSpheres s;
  const PinholeIntrinsics K = small_camera();
  perception::TsdfVolume tsdf(workspace(), kTrunc);
  perception::SemanticGrid semantic(workspace());
  for (const Pose& T : views_all_around(20)) {
    perception::Observation obs;
    obs.intrinsics = K;
    obs.T_world_camera = T;
    Mask mask;
    obs.depth = render_depth(s.spheres, K, T, &mask);
    tsdf.integrate(obs.depth, K, T);
    semantic.integrate(obs, {{"ball", 1.0, mask}}, 0.5);
  }
  const ReconstructionMetrics m = evaluate_reconstruction(s.gt, 0, tsdf, &semantic, "ball");
  EXPECT_EQ(m.box, semantic.bounding_box("ball"));
  EXPECT_EQ(m.labelled_voxels, static_cast<std::int64_t>(semantic.labelled_count("ball")));
  EXPECT_GT(m.semantic_recall, 0.9);
  EXPECT_GT(m.semantic_precision, 0.99);
  EXPECT_TRUE(m.box_contains_target_within_voxel);
  // An unknown class labels nothing.
  const ReconstructionMetrics none = evaluate_reconstruction(s.gt, 0, tsdf, &semantic, "mug");
  EXPECT_EQ(none.labelled_voxels, 0);
  EXPECT_TRUE(none.box.empty());
}

TEST(ReconstructionMetrics, RejectsMismatchedInput) {
  const TwoSpheres s;
  ArrayMap map = perfect_map(s.gt, [](std::size_t) { return true; });
  EXPECT_THROW(evaluate_reconstruction(s.gt, 2, map.view()), InputError);
  MapArrays too_far = map.view();
  too_far.truncation = 0.05;  // beyond the ground truth's 3 cm band
  EXPECT_THROW(evaluate_reconstruction(s.gt, 0, too_far), InputError);
  map.weights.pop_back();
  EXPECT_THROW(evaluate_reconstruction(s.gt, 0, map.view()), InputError);
  const perception::TsdfVolume other(GridSpec(Eigen::Vector3d::Zero(), 0.3, 40), kTrunc);
  EXPECT_THROW(evaluate_reconstruction(s.gt, 0, other), InputError);
}

TEST(ReconstructionMetrics, JsonHasEveryFieldAndNullForAnEmptyBox) {
  const TwoSpheres s;
  const ArrayMap map = perfect_map(s.gt, [](std::size_t) { return true; });
  const ReconstructionMetrics m = evaluate_reconstruction(s.gt, 0, map.view());
  const nlohmann::json j = nlohmann::json::parse(m.to_json());
  EXPECT_DOUBLE_EQ(j.at("target_coverage").get<double>(), 1.0);
  EXPECT_TRUE(j.at("box").is_null());
  EXPECT_EQ(j.at("true_box").at("lo").size(), 3u);
  EXPECT_EQ(j.size(), 20u);
}

}  // namespace
}  // namespace nbvgrasp::eval
