// TsdfVolume against exact analytic depth images (spheres, boxes, planes).

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/mesh_io.hpp"
#include "nbvgrasp/core/npy.hpp"
#include "nbvgrasp/core/triangle_mesh.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"
#include "perception_test_scenes.hpp"

namespace nbvgrasp {
namespace {

using perception::TsdfVolume;

const Eigen::Vector3d kCenter(0.5, 0.0, 0.1);

GridSpec workspace(int n) { return GridSpec(Eigen::Vector3d(0.35, -0.15, -0.05), 0.3, n); }

TsdfVolume make_volume(int n) { return TsdfVolume(workspace(n), 4.0 * 0.3 / n); }

void integrate_views(TsdfVolume* vol, const test::AnalyticScene& scene,
                     const std::vector<Pose>& views) {
  const PinholeIntrinsics K;
  for (const Pose& T : views) {
    vol->integrate(scene.render(K, T));
  }
}

// Root mean square of the distance between points and the shape's surface.
double surface_rmse(const std::vector<Eigen::Vector3d>& pts, const test::AnalyticShape& shape) {
  double acc = 0;
  for (const auto& p : pts) acc += std::pow(shape.signed_distance(p), 2);
  return std::sqrt(acc / std::max<std::size_t>(1, pts.size()));
}

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("nbvgrasp_perception_" + name)).string();
}

class TsdfShapes : public ::testing::TestWithParam<int> {};

TEST_P(TsdfShapes, SphereZeroCrossingWithinHalfVoxel) {
  const int n = GetParam();
  TsdfVolume vol = make_volume(n);
  const test::AnalyticShape s = test::sphere(kCenter, 0.06);
  integrate_views(&vol, {{s}}, test::ring_views(kCenter, 0.45, 6, 35, true, true));
  const auto pts = vol.surface_points();
  ASSERT_GT(pts.size(), 100u);
  EXPECT_LT(surface_rmse(pts, s), 0.5 * vol.grid().voxel_size());
  const TriangleMesh mesh = vol.extract_surface();
  ASSERT_FALSE(mesh.empty());
  EXPECT_LT(surface_rmse(mesh.vertices, s), 0.5 * vol.grid().voxel_size());
}

TEST_P(TsdfShapes, BoxZeroCrossingWithinHalfVoxel) {
  const int n = GetParam();
  TsdfVolume vol = make_volume(n);
  const test::AnalyticShape b = test::box(kCenter, Eigen::Vector3d(0.05, 0.04, 0.03));
  // Face-on views: see BoxEdgesSeenObliquelyStayWithinTruncation for grazing views.
  integrate_views(&vol, {{b}}, test::axis_views(kCenter, 0.45));
  const auto pts = vol.surface_points();
  ASSERT_GT(pts.size(), 100u);
  EXPECT_LT(surface_rmse(pts, b), 0.5 * vol.grid().voxel_size());
  EXPECT_LT(surface_rmse(vol.extract_surface().vertices, b), 0.5 * vol.grid().voxel_size());
}

TEST_P(TsdfShapes, BoxEdgesSeenObliquelyStayWithinTruncation) {
  // Projective distances with uniform weights (Curless & Levoy, KinectFusion, Open3D) put negative
  // values behind an edge that a ray clips at a grazing angle, so spurious zero crossings appear up
  // to about one truncation distance outside the faces next to edges. Most of the surface stays
  // exact.
  const int n = GetParam();
  TsdfVolume vol = make_volume(n);
  const test::AnalyticShape b = test::box(kCenter, Eigen::Vector3d(0.05, 0.04, 0.03));
  integrate_views(&vol, {{b}}, test::ring_views(kCenter, 0.45, 6, 35, true, true));
  std::vector<double> err;
  for (const auto& p : vol.surface_points()) err.push_back(std::abs(b.signed_distance(p)));
  ASSERT_GT(err.size(), 100u);
  std::sort(err.begin(), err.end());
  EXPECT_LT(err[err.size() / 2], 0.6 * vol.grid().voxel_size());
  EXPECT_LT(err.back(), vol.truncation());
}

TEST_P(TsdfShapes, SignCorrectOnBothSides) {
  const int n = GetParam();
  TsdfVolume vol = make_volume(n);
  const test::AnalyticShape s = test::sphere(kCenter, 0.06);
  integrate_views(&vol, {{s}}, test::ring_views(kCenter, 0.45, 6, 35, true, true));
  const GridSpec& g = vol.grid();
  const double h = g.voxel_size();
  int inside = 0, outside = 0;
  for (std::size_t i = 0; i < g.voxel_count(); ++i) {
    const VoxelIndex v = g.unlinear(i);
    if (!vol.observed(v)) continue;
    const double sd = s.signed_distance(g.voxel_center(v));
    // Inside, every ray through the voxel hits the surface first: always negative.
    if (sd < -h) {
      EXPECT_LT(vol.value(v), 0.0f) << "inside voxel " << v.transpose();
      ++inside;
    }
    // Farther out than the truncation band (with margin for the depth-vs-range factor): free.
    if (sd > 1.5 * vol.truncation()) {
      EXPECT_GT(vol.value(v), 0.0f) << "outside voxel " << v.transpose();
      ++outside;
    }
  }
  EXPECT_GT(inside, 10);
  EXPECT_GT(outside, 1000);
}

TEST_P(TsdfShapes, FullyObservedSphereSurfaceIsClosed) {
  TsdfVolume vol = make_volume(GetParam());
  integrate_views(&vol, {{test::sphere(kCenter, 0.06)}},
                  test::ring_views(kCenter, 0.45, 8, 35, true, true));
  const TriangleMesh mesh = vol.extract_surface();
  const MeshTopology topo = analyze_topology(mesh);
  EXPECT_TRUE(topo.closed()) << topo.describe();
  EXPECT_TRUE(topo.manifold()) << topo.describe();
  // Oriented toward the free side: outward normals give a positive volume close to the sphere's.
  const double v_true = 4.0 / 3.0 * M_PI * std::pow(0.06, 3);
  // Multi-view averaging pulls the zero level slightly outward (voxels just outside are "behind"
  // the sphere from some views): about +6% volume at 40^3 (1.2 mm of 60 mm radius).
  EXPECT_NEAR(mesh.signed_volume(), v_true, 0.1 * v_true);
}

INSTANTIATE_TEST_SUITE_P(Resolutions, TsdfShapes, ::testing::Values(40, 80));

TEST(Tsdf, UnobservedSpaceBehindObjectKeepsWeightZero) {
  TsdfVolume vol = make_volume(40);
  const test::AnalyticShape s = test::sphere(kCenter, 0.06);
  // One view from -x: the far side (+x) of the sphere and its shadow stay unobserved.
  const Pose T = hemisphere_view(kCenter, 0.45, M_PI, 0.0);
  integrate_views(&vol, {{s}}, {T});
  const GridSpec& g = vol.grid();
  EXPECT_FALSE(vol.observed(g.voxel_of(kCenter)));  // 6 cm deep > 3 cm truncation
  for (double x = 0.57; x < 0.65; x += 0.01)
    EXPECT_FALSE(vol.observed(g.voxel_of({x, 0.0, 0.1}))) << x;
  // The near side in front of the sphere is observed free space.
  EXPECT_TRUE(vol.observed(g.voxel_of({0.40, 0.0, 0.1})));
  EXPECT_FLOAT_EQ(vol.value(g.voxel_of({0.40, 0.0, 0.1})), 1.0f);
  // Just behind the visible surface point (0.44, 0, 0.1): negative, within truncation.
  EXPECT_LT(vol.value(g.voxel_of({0.452, 0.0, 0.1})), 0.0f);
}

TEST(Tsdf, NanZeroAndFarDepthAreIgnored) {
  const PinholeIntrinsics K;
  const Pose T = hemisphere_view(kCenter, 0.45, M_PI, deg_to_rad(40));
  const test::AnalyticScene scene{{test::sphere(kCenter, 0.06)}, true, 0.0};
  const perception::Observation obs = scene.render(K, T);

  // Invalidating pixels with NaN, 0, negative or beyond max depth gives exactly the volume of the
  // image with those pixels set to 0.
  DepthImage bad = obs.depth, zeroed = obs.depth;
  for (int v = 0; v < K.height; ++v)
    for (int u = 0; u < K.width; ++u) {
      const int m = (u / 7 + v / 5) % 4;
      if (m == 0) continue;
      bad.at(u, v) = m == 1 ? std::numeric_limits<float>::quiet_NaN() : (m == 2 ? 2.5f : -0.3f);
      zeroed.at(u, v) = 0.0f;
    }
  TsdfVolume a = make_volume(40), b = make_volume(40);
  a.integrate(bad, K, T, 2.0);
  b.integrate(zeroed, K, T, 2.0);
  EXPECT_EQ(a.values(), b.values());
  EXPECT_EQ(a.weights(), b.weights());
  EXPECT_GT(a.observed_count(), 1000u);

  TsdfVolume c = make_volume(40);
  c.integrate(DepthImage(K.width, K.height, std::numeric_limits<float>::quiet_NaN()), K, T);
  c.integrate(DepthImage(K.width, K.height, 0.0f), K, T);
  c.integrate(DepthImage(K.width, K.height, 1.5f), K, T, 1.0);  // all beyond max_depth
  EXPECT_EQ(c.observed_count(), 0u);
}

TEST(Tsdf, PlaneGivesAnalyticValuesAndRunningAverage) {
  // Camera 1 m above the workspace looking straight down at the plane z = z0: every voxel column
  // sees the same depth, so tsdf = clamp((z - z0) / trunc, -1, 1) exactly, unobserved below z0 -
  // trunc.
  TsdfVolume vol = make_volume(40);
  const PinholeIntrinsics K;
  const Pose T = look_at(Eigen::Vector3d(0.5, 0.0, 1.1), kCenter, Eigen::Vector3d::UnitX());
  const double z0 = 0.0731, z1 = 0.0902;
  vol.integrate(DepthImage(K.width, K.height, static_cast<float>(1.1 - z0)), K, T);
  const GridSpec& g = vol.grid();
  const double tr = vol.truncation();
  for (int k = 0; k < 40; ++k) {
    const VoxelIndex v(20, 17, k);
    const double z = g.voxel_center(v).z();
    if (z - z0 < -tr) {
      EXPECT_FALSE(vol.observed(v)) << k;
      EXPECT_FLOAT_EQ(vol.value(v), 1.0f);
    } else {
      EXPECT_EQ(vol.weight(v), 1.0f) << k;
      EXPECT_NEAR(vol.value(v), std::min(1.0, (z - z0) / tr), 1e-4) << k;
    }
  }
  // Second image at another depth: the running average of the two (weight 2 where both update).
  vol.integrate(DepthImage(K.width, K.height, static_cast<float>(1.1 - z1)), K, T);
  for (int k = 0; k < 40; ++k) {
    const VoxelIndex v(3, 31, k);
    const double z = g.voxel_center(v).z();
    const bool in0 = z - z0 >= -tr, in1 = z - z1 >= -tr;
    const double t0 = std::min(1.0, (z - z0) / tr), t1 = std::min(1.0, (z - z1) / tr);
    if (in0 && in1) {
      EXPECT_EQ(vol.weight(v), 2.0f);
      EXPECT_NEAR(vol.value(v), 0.5 * (t0 + t1), 1e-4) << k;
    } else if (in0) {
      EXPECT_EQ(vol.weight(v), 1.0f);
      EXPECT_NEAR(vol.value(v), t0, 1e-4) << k;
    } else {
      EXPECT_FALSE(vol.observed(v));
    }
  }
}

TEST(Tsdf, VgnGridConvention) {
  TsdfVolume vol = make_volume(40);
  const PinholeIntrinsics K;
  const Pose T = look_at(Eigen::Vector3d(0.5, 0.0, 1.1), kCenter, Eigen::Vector3d::UnitX());
  vol.integrate(DepthImage(K.width, K.height, static_cast<float>(1.1 - 0.0731)), K, T);
  const std::vector<float> vgn = vol.vgn_grid();
  ASSERT_EQ(vgn.size(), vol.grid().voxel_count());
  int band = 0, zeros_free = 0, zeros_unobserved = 0;
  for (std::size_t i = 0; i < vgn.size(); ++i) {
    const float t = vol.values()[i];
    if (vol.weights()[i] == 0.0f) {
      EXPECT_EQ(vgn[i], 0.0f);
      ++zeros_unobserved;
    } else if (std::abs(t) >= 0.98f) {
      EXPECT_EQ(vgn[i], 0.0f);
      ++zeros_free;
    } else {
      EXPECT_FLOAT_EQ(vgn[i], 0.5f * (t + 1.0f));
      EXPECT_GE(vgn[i], 0.01f);
      EXPECT_LE(vgn[i], 0.99f);
      ++band;
    }
  }
  // Plane at 0.0731: the band spans the voxel layers within 3 cm on either side that are observed.
  EXPECT_EQ(band % (40 * 40), 0);
  EXPECT_GE(band / 1600, 7);
  EXPECT_LE(band / 1600, 8);
  EXPECT_GT(zeros_free, 0);
  EXPECT_GT(zeros_unobserved, 0);
}

TEST(Tsdf, CameraInsideWorkspaceOnlyUpdatesVoxelsInFront) {
  TsdfVolume vol = make_volume(40);
  const PinholeIntrinsics K;
  // Inside W at x = 0.4, looking along +x at a wall at x = 0.6.
  const Pose T = look_at(Eigen::Vector3d(0.4, 0.0, 0.1), Eigen::Vector3d(1.0, 0.0, 0.1));
  vol.integrate(DepthImage(K.width, K.height, 0.2f), K, T);
  const GridSpec& g = vol.grid();
  for (double x = 0.355; x < 0.4; x += 0.0075)
    EXPECT_FALSE(vol.observed(g.voxel_of({x, 0.0, 0.1}))) << x;
  EXPECT_FLOAT_EQ(vol.value(g.voxel_of({0.5, 0.0, 0.1})), 1.0f);
  EXPECT_TRUE(vol.observed(g.voxel_of({0.5, 0.0, 0.1})));
  EXPECT_LT(vol.value(g.voxel_of({0.61, 0.0, 0.1})), 0.0f);
}

TEST(Tsdf, CameraLookingAwayChangesNothing) {
  TsdfVolume vol = make_volume(40);
  const PinholeIntrinsics K;
  const Eigen::Vector3d eye = kCenter + Eigen::Vector3d(-0.45, 0.0, 0.2);
  const Pose T = look_at(eye, eye + (eye - kCenter));
  vol.integrate(DepthImage(K.width, K.height, 1.0f), K, T);
  EXPECT_EQ(vol.observed_count(), 0u);
  for (float v : vol.values()) ASSERT_EQ(v, 1.0f);
}

TEST(Tsdf, InterpolationAndGradientGiveSurfaceNormals) {
  TsdfVolume vol = make_volume(40);
  const test::AnalyticShape s = test::sphere(kCenter, 0.06);
  integrate_views(&vol, {{s}}, test::ring_views(kCenter, 0.45, 6, 35, true, true));
  int checked = 0;
  double mean_dot = 0.0;
  for (const Eigen::Vector3d& p : vol.surface_points()) {
    const auto val = vol.interpolate(p);
    const auto grad = vol.gradient(p);
    if (!val || !grad) continue;
    EXPECT_NEAR(*val, 0.0, 0.1);
    const double dot = grad->normalized().dot((p - kCenter).normalized());
    EXPECT_GT(dot, 0.7);
    mean_dot += dot;
    ++checked;
  }
  ASSERT_GT(checked, 100);
  EXPECT_GT(mean_dot / checked, 0.97);
  EXPECT_FALSE(vol.interpolate(kCenter).has_value());  // deep inside: unobserved
  EXPECT_FALSE(vol.interpolate(Eigen::Vector3d(2.0, 0.0, 0.0)).has_value());
  EXPECT_FALSE(
      vol.gradient(Eigen::Vector3d(0.5, 0.0, -0.049)).has_value());  // below the first centre
}

TEST(Tsdf, TrilinearInterpolationOfAPlaneIsExact) {
  TsdfVolume vol = make_volume(40);
  const PinholeIntrinsics K;
  const Pose T = look_at(Eigen::Vector3d(0.5, 0.0, 1.1), kCenter, Eigen::Vector3d::UnitX());
  vol.integrate(DepthImage(K.width, K.height, static_cast<float>(1.1 - 0.0731)), K, T);
  const Eigen::Vector3d p(0.4512, 0.0333, 0.081);
  ASSERT_TRUE(vol.interpolate(p).has_value());
  EXPECT_NEAR(*vol.interpolate(p), (0.081 - 0.0731) / vol.truncation(), 1e-4);
  const auto grad = vol.gradient(p);
  ASSERT_TRUE(grad.has_value());
  EXPECT_NEAR(grad->z(), 1.0 / vol.truncation(), 1e-2);
  EXPECT_NEAR(grad->x(), 0.0, 1e-3);
  EXPECT_NEAR(grad->y(), 0.0, 1e-3);
}

TEST(Tsdf, NpyExportRoundTrips) {
  TsdfVolume vol = make_volume(40);
  integrate_views(&vol, {{test::sphere(kCenter, 0.06)}},
                  test::ring_views(kCenter, 0.45, 3, 35, false, false));
  const std::string prefix = temp_path("tsdf");
  vol.write_npy(prefix);
  std::vector<std::size_t> shape;
  EXPECT_EQ(read_npy<float>(prefix + "_tsdf.npy", &shape), vol.values());
  EXPECT_EQ(shape, (std::vector<std::size_t>{40, 40, 40}));
  EXPECT_EQ(read_npy<float>(prefix + "_weight.npy", &shape), vol.weights());
  vol.write_vgn_npy(prefix + "_vgn.npy");
  EXPECT_EQ(read_npy<float>(prefix + "_vgn.npy", &shape), vol.vgn_grid());
}

TEST(Tsdf, PlyExportsReadBack) {
  TsdfVolume vol = make_volume(40);
  integrate_views(&vol, {{test::sphere(kCenter, 0.06)}},
                  test::ring_views(kCenter, 0.45, 6, 35, true, true));
  const std::string path = temp_path("surface.ply");
  vol.write_surface_ply(path);
  const TriangleMesh mesh = read_ply(path);
  EXPECT_EQ(mesh.faces.size(), vol.extract_surface().faces.size());
  vol.write_point_cloud_ply(temp_path("points.ply"));
  EXPECT_GT(std::filesystem::file_size(temp_path("points.ply")), vol.surface_points().size() * 12);
  EXPECT_THROW(vol.write_surface_ply("/nonexistent_dir/x.ply"), InputError);
}

TEST(Tsdf, ResetAndConfigConstructor) {
  Config cfg;
  TsdfVolume vol(cfg);
  EXPECT_EQ(vol.grid().resolution(), 40);
  EXPECT_NEAR(vol.truncation(), 0.03, 1e-12);
  integrate_views(&vol, {{test::sphere(kCenter, 0.06)}},
                  {hemisphere_view(kCenter, 0.45, M_PI, 0.5)});
  EXPECT_GT(vol.observed_count(), 0u);
  vol.reset();
  EXPECT_EQ(vol.observed_count(), 0u);
}

// Straightforward per-voxel loop (the definition) that the vectorised column kernel must match bit
// for bit; resolution 37 also exercises the scalar tail of each column.
std::vector<float> reference_integration(const GridSpec& g, float trunc, const DepthImage& depth,
                                         const PinholeIntrinsics& K, const Pose& T_world_camera) {
  std::vector<float> vals(g.voxel_count(), 1.0f);
  const Pose T = T_world_camera.inverse();
  for (std::size_t i = 0; i < g.voxel_count(); ++i) {
    const Eigen::Vector3d p = T * g.voxel_center(g.unlinear(i));
    if (p.z() <= 1e-6) continue;
    const Eigen::Vector2d uv = K.project(p);
    const int u = static_cast<int>(std::floor(uv.x() + 0.5)),
              v = static_cast<int>(std::floor(uv.y() + 0.5));
    if (!depth.contains(u, v)) continue;
    const float d = depth.at(u, v);
    if (!(d > 0.0f && d <= 2.0f)) continue;
    const double sdf = d - p.z();
    if (sdf < -trunc) continue;
    vals[i] = static_cast<float>(std::min(1.0, sdf / trunc));
  }
  return vals;
}

TEST(Tsdf, VectorisedKernelMatchesPerVoxelDefinition) {
  const GridSpec g = GridSpec(Eigen::Vector3d(0.35, -0.15, -0.05), 0.3, 37);
  TsdfVolume vol(g, 4 * g.voxel_size());
  const test::AnalyticScene scene{
      {test::sphere(kCenter, 0.06), test::box({0.42, 0.08, 0.03}, {0.03, 0.03, 0.03})}, true, 0.0};
  const PinholeIntrinsics K;
  const Pose T = hemisphere_view(kCenter, 0.45, 2.5, deg_to_rad(50));
  const perception::Observation obs = scene.render(K, T);
  vol.integrate(obs.depth, K, T);
  const std::vector<float> ref =
      reference_integration(g, static_cast<float>(vol.truncation()), obs.depth, K, T);
  // The reference works in double: values agree to float rounding except for voxels within rounding
  // of a pixel border or of the truncation limit.
  std::size_t differ = 0;
  for (std::size_t i = 0; i < ref.size(); ++i)
    if (std::abs(ref[i] - vol.values()[i]) > 1e-4f) ++differ;
  EXPECT_LE(differ, 5u) << differ << " of " << ref.size();
  EXPECT_GT(vol.observed_count(), ref.size() / 3);
}

TEST(Tsdf, RejectsBadInput) {
  EXPECT_THROW(TsdfVolume(workspace(40), 0.0), InputError);
  EXPECT_THROW(TsdfVolume(workspace(40), std::nan("")), InputError);
  TsdfVolume vol = make_volume(40);
  const PinholeIntrinsics K;
  EXPECT_THROW(vol.integrate(DepthImage(320, 240, 0.5f), K, Pose::Identity()), InputError);
  Pose bad = Pose::Identity();
  bad.translation().x() = std::nan("");
  EXPECT_THROW(vol.integrate(DepthImage(K.width, K.height, 0.5f), K, bad), InputError);
}

}  // namespace
}  // namespace nbvgrasp
