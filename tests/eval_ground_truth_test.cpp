// Ground truth (occupancy, SDF, labels, surface voxels) and visibility of posed meshes against
// analytic shapes and hand counts.
#include <algorithm>
#include <cmath>
#include <limits>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/eval/ground_truth.hpp"
#include "nbvgrasp/eval/visibility.hpp"
#include "test_shapes.hpp"

namespace nbvgrasp::eval {
namespace {

double box_sdf(const Eigen::Vector3d& p_local, const Eigen::Vector3d& half) {
  const Eigen::Vector3d q = p_local.cwiseAbs() - half;
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

Pose some_rotation(const Eigen::Vector3d& position) {
  Pose T = Pose::Identity();
  T.linear() = (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = position;
  return T;
}

// A grid of side 0.3 m centred at c.
GridSpec grid_around(const Eigen::Vector3d& c, int n) {
  return GridSpec(c - Eigen::Vector3d::Constant(0.15), 0.3, n);
}

double occupied_volume(const GroundTruthVolume& gt, int object) {
  return static_cast<double>(gt.occupied_count(object)) * std::pow(gt.grid().voxel_size(), 3);
}

TEST(GroundTruth, RotatedCubeVolumeWithinOnePercentAt80) {
  const TriangleMesh cube = test::make_box(Eigen::Vector3d::Constant(0.12));
  const Eigen::Vector3d c(0.5, 0.0, 0.1);
  const SceneGeometry scene({{&cube, some_rotation(c)}}, /*with_table=*/false);
  const GroundTruthVolume gt = compute_ground_truth(scene, grid_around(c, 80));
  const double v = 0.12 * 0.12 * 0.12;
  EXPECT_NEAR(occupied_volume(gt, 0), v, 0.01 * v);
}

TEST(GroundTruth, SphereVolumeWithinOnePercentAt80) {
  const double r = 0.1;
  const TriangleMesh sphere = test::make_sphere(r, 64, 128);
  const Eigen::Vector3d c(0.5, 0.0, 0.1);
  const SceneGeometry scene({{&sphere, some_rotation(c)}}, false);
  const GroundTruthVolume gt = compute_ground_truth(scene, grid_around(c, 80));
  const double v = 4.0 / 3.0 * M_PI * r * r * r;
  EXPECT_NEAR(occupied_volume(gt, 0), v, 0.01 * v);
}

TEST(GroundTruth, SphereSdfWithinHalfAVoxelOfAnalytic) {
  const double r = 0.08;
  const TriangleMesh sphere = test::make_sphere(r, 32, 64);
  const Eigen::Vector3d c(0.51, -0.013, 0.104);
  const SceneGeometry scene({{&sphere, some_rotation(c)}}, false);
  GroundTruthOptions o;
  o.sdf_band = 0.03;
  const GridSpec grid = grid_around(Eigen::Vector3d(0.5, 0, 0.1), 80);
  const GroundTruthVolume gt = compute_ground_truth(scene, grid, o);
  double worst = 0.0;
  for (std::size_t i = 0; i < grid.voxel_count(); ++i) {
    const VoxelIndex v = grid.unlinear(i);
    const double analytic =
        std::clamp((grid.voxel_center(v) - c).norm() - r, -o.sdf_band, o.sdf_band);
    worst = std::max(worst, std::abs(gt.sdf(v) - analytic));
  }
  EXPECT_LT(worst, 0.5 * grid.voxel_size());
}

TEST(GroundTruth, BoxSdfMatchesAnalyticInsideAndOutside) {
  const Eigen::Vector3d size(0.1, 0.06, 0.04);
  const TriangleMesh box = test::make_box(size);
  const Pose T = some_rotation(Eigen::Vector3d(0.49, 0.01, 0.1));
  const SceneGeometry scene({{&box, T}}, false);
  const GridSpec grid = grid_around(Eigen::Vector3d(0.5, 0, 0.1), 40);
  const GroundTruthVolume gt = compute_ground_truth(scene, grid);
  double worst = 0.0;
  for (std::size_t i = 0; i < grid.voxel_count(); ++i) {
    const VoxelIndex v = grid.unlinear(i);
    const double analytic = std::clamp(box_sdf(T.inverse() * grid.voxel_center(v), 0.5 * size),
                                       -gt.sdf_band(), gt.sdf_band());
    worst = std::max(worst, std::abs(gt.sdf(v) - analytic));
  }
  // The box mesh is exact: only float storage separates the two.
  EXPECT_LT(worst, 1e-6);
}

// The Lipschitz skipping and sign propagation must give exactly what per-voxel queries give, on a
// real, non-convex object.
TEST(GroundTruth, AcceleratedTraversalEqualsBruteForceOnYcbMesh) {
  const ObjectCatalog catalog =
      ObjectCatalog::load(std::string(NBVGRASP_TEST_DATA_DIR) + "/objects/catalog.json");
  const TriangleMesh& mug = catalog.collision_mesh("025_mug");
  const Pose T = some_rotation(Eigen::Vector3d(0.5, 0.02, 0.06));
  const SceneGeometry scene({{&mug, T}}, true);
  const GridSpec grid = grid_around(Eigen::Vector3d(0.5, 0, 0.1), 32);
  const GroundTruthVolume gt = compute_ground_truth(scene, grid);
  const MeshQuery query(mug);
  const double band = gt.sdf_band();
  int label_mismatches = 0;
  double worst = 0.0;
  for (std::size_t i = 0; i < grid.voxel_count(); ++i) {
    const VoxelIndex v = grid.unlinear(i);
    const Eigen::Vector3d p = grid.voxel_center(v);
    const Eigen::Vector3d q = T.inverse() * p;
    const bool in_mug = query.inside(q);
    const double sd =
        std::min(std::clamp(query.signed_distance(q), -band, band), std::clamp(p.z(), -band, band));
    worst = std::max(worst, std::abs(gt.sdf(v) - sd));
    const std::int32_t expected = in_mug ? 1 : (p.z() < 0.0 ? kTableVoxelLabel : 0);
    if (gt.label(v) != expected) ++label_mismatches;
  }
  EXPECT_LT(worst, 1e-6);
  EXPECT_EQ(label_mismatches, 0);
}

TEST(GroundTruth, LabelsObjectsTableAndFreeSpace) {
  const TriangleMesh a = test::make_box(Eigen::Vector3d(0.06, 0.06, 0.06));
  const TriangleMesh b = test::make_sphere(0.03, 16, 32);
  Pose Ta = Pose::Identity(), Tb = Pose::Identity();
  Ta.translation() = Eigen::Vector3d(0.45, -0.05, 0.03);
  Tb.translation() = Eigen::Vector3d(0.56, 0.06, 0.03);
  const SceneGeometry scene({{&a, Ta}, {&b, Tb}}, true, 0.0);
  const GridSpec grid(Eigen::Vector3d(0.35, -0.15, -0.05), 0.3, 40);
  const GroundTruthVolume gt = compute_ground_truth(scene, grid);
  EXPECT_EQ(gt.label(grid.voxel_of(Eigen::Vector3d(0.45, -0.05, 0.03))), 1);
  EXPECT_EQ(gt.label(grid.voxel_of(Eigen::Vector3d(0.56, 0.06, 0.03))), 2);
  EXPECT_EQ(gt.label(grid.voxel_of(Eigen::Vector3d(0.5, 0.1, -0.02))), kTableVoxelLabel);
  EXPECT_EQ(gt.label(grid.voxel_of(Eigen::Vector3d(0.6, -0.1, 0.1))), 0);
  EXPECT_FALSE(gt.occupied(grid.voxel_of(Eigen::Vector3d(0.6, -0.1, 0.1))));
  EXPECT_TRUE(gt.occupied(grid.voxel_of(Eigen::Vector3d(0.5, 0.1, -0.02))));
  // The table's signed distance is the height above it.
  const VoxelIndex free_v = grid.voxel_of(Eigen::Vector3d(0.38, 0.13, 0.01));
  EXPECT_NEAR(gt.sdf(free_v), grid.voxel_center(free_v).z(), 1e-6);
}

TEST(GroundTruth, TableVoxelsAbsentWithoutTable) {
  const TriangleMesh a = test::make_box(Eigen::Vector3d(0.06, 0.06, 0.06));
  Pose Ta = Pose::Identity();
  Ta.translation() = Eigen::Vector3d(0.5, 0.0, 0.03);
  const GridSpec grid(Eigen::Vector3d(0.35, -0.15, -0.05), 0.3, 20);
  const GroundTruthVolume gt = compute_ground_truth(SceneGeometry({{&a, Ta}}, false), grid);
  EXPECT_EQ(std::count(gt.labels().begin(), gt.labels().end(), kTableVoxelLabel), 0);
  EXPECT_EQ(gt.label(grid.voxel_of(Eigen::Vector3d(0.4, 0.1, -0.04))), 0);
}

TEST(GroundTruth, SurfaceVoxelsAreThoseWithinHalfADiagonal) {
  const Eigen::Vector3d size(0.08, 0.05, 0.07);
  const TriangleMesh box = test::make_box(size);
  const Pose T = some_rotation(Eigen::Vector3d(0.5, 0.0, 0.1));
  const GridSpec grid = grid_around(Eigen::Vector3d(0.5, 0, 0.1), 40);
  const GroundTruthVolume gt = compute_ground_truth(SceneGeometry({{&box, T}}, false), grid);
  const auto& surface = gt.surface_voxels(0);
  ASSERT_TRUE(std::is_sorted(surface.begin(), surface.end()));
  const double hd = 0.5 * std::sqrt(3.0) * grid.voxel_size();
  int wrong = 0, expected = 0;
  for (std::size_t i = 0; i < grid.voxel_count(); ++i) {
    const double d =
        std::abs(box_sdf(T.inverse() * grid.voxel_center(grid.unlinear(i)), 0.5 * size));
    const bool listed =
        std::binary_search(surface.begin(), surface.end(), static_cast<std::uint32_t>(i));
    if (d < hd - 1e-7) ++expected;
    if ((d < hd - 1e-7 && !listed) || (d > hd + 1e-7 && listed)) ++wrong;
  }
  EXPECT_GT(expected, 500);
  EXPECT_EQ(wrong, 0);
}

TEST(GroundTruth, ObjectBoxCoversTheVoxelsOfTheObject) {
  const TriangleMesh box = test::make_box(Eigen::Vector3d(0.05, 0.05, 0.05));
  Pose T = Pose::Identity();
  T.translation() = Eigen::Vector3d(0.5, 0.0, 0.025);
  const GridSpec grid(Eigen::Vector3d(0.35, -0.15, -0.05), 0.3, 40);
  const GroundTruthVolume gt = compute_ground_truth(SceneGeometry({{&box, T}}), grid);
  const VoxelBox b = gt.object_box(0);
  EXPECT_EQ(b.lo, grid.voxel_of(Eigen::Vector3d(0.475, -0.025, 0.0)));
  EXPECT_EQ(b.hi, grid.voxel_of(Eigen::Vector3d(0.525, 0.025, 0.05)));
  for (const std::uint32_t i : gt.surface_voxels(0)) {
    // Every surface voxel containing a surface point is in the box; those just outside are not.
    const Eigen::Vector3d p = grid.voxel_center(grid.unlinear(i));
    if ((p - T.translation()).cwiseAbs().maxCoeff() <= 0.025) {
      EXPECT_TRUE(b.contains(grid.unlinear(i)));
    }
  }
}

TEST(GroundTruth, RejectsBadInput) {
  TriangleMesh open = test::make_box(Eigen::Vector3d::Constant(0.05));
  open.faces.pop_back();
  EXPECT_THROW(SceneGeometry({{&open, Pose::Identity()}}), InputError);
  EXPECT_THROW(SceneGeometry({{nullptr, Pose::Identity()}}), InputError);
  const TriangleMesh box = test::make_box(Eigen::Vector3d::Constant(0.05));
  Pose bad = Pose::Identity();
  bad.linear() *= 2.0;
  EXPECT_THROW(SceneGeometry({{&box, bad}}), InputError);
  GroundTruthOptions o;
  o.sdf_band = 0.0;
  EXPECT_THROW(compute_ground_truth(SceneGeometry({{&box, Pose::Identity()}}),
                                    GridSpec(Eigen::Vector3d::Zero(), 0.3, 8), o),
               InputError);
}

TEST(GroundTruth, SameResultOnOneThreadAndOnMany) {
  const ObjectCatalog catalog =
      ObjectCatalog::load(std::string(NBVGRASP_TEST_DATA_DIR) + "/objects/catalog.json");
  std::vector<PosedMesh> objects;
  const std::vector<std::string> ids = {"025_mug", "005_tomato_soup_can", "013_apple"};
  for (std::size_t i = 0; i < ids.size(); ++i)
    objects.push_back(
        {&catalog.render_mesh(ids[i]),
         some_rotation(Eigen::Vector3d(0.45 + 0.06 * static_cast<double>(i), 0.0, 0.06))});
  const GridSpec grid = grid_around(Eigen::Vector3d(0.5, 0, 0.1), 40);
  const auto compute = [&](std::size_t threads) {
    const tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    return compute_ground_truth(SceneGeometry(objects), grid);
  };
  const GroundTruthVolume serial = compute(1), parallel = compute(4);
  EXPECT_EQ(serial.sdf_values(), parallel.sdf_values());
  EXPECT_EQ(serial.labels(), parallel.labels());
  for (int i = 0; i < 3; ++i) EXPECT_EQ(serial.surface_voxels(i), parallel.surface_voxels(i));
}

TEST(GroundTruth, ParallelBuildReportsTheFirstBadObject) {
  TriangleMesh open = test::make_box(Eigen::Vector3d::Constant(0.05));
  open.faces.pop_back();
  const TriangleMesh box = test::make_box(Eigen::Vector3d::Constant(0.05));
  try {
    SceneGeometry({{&box, Pose::Identity()}, {&open, Pose::Identity()}, {&open, Pose::Identity()}});
    FAIL() << "an open mesh was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("object 1:"), std::string::npos) << e.what();
  }
}

TEST(GroundTruth, CacheSharesOneTreePerMesh) {
  const TriangleMesh box = test::make_box(Eigen::Vector3d::Constant(0.05));
  const TriangleMesh sphere = test::make_sphere(0.02, 8, 16);
  MeshQueryCache cache;
  const SceneGeometry s1(
      {{&box, Pose::Identity()}, {&box, Pose::Identity()}, {&sphere, Pose::Identity()}}, true, 0.0,
      &cache);
  const SceneGeometry s2({{&sphere, Pose::Identity()}}, true, 0.0, &cache);
  EXPECT_EQ(cache.size(), 2u);
  EXPECT_EQ(s1.object(0).query.get(), s1.object(1).query.get());
  EXPECT_EQ(s1.object(2).query.get(), s2.object(0).query.get());
}

TEST(MeshQuery, FirstHitAndSegmentOnAUnitBox) {
  const MeshQuery q(test::make_box(Eigen::Vector3d::Constant(1.0)));
  EXPECT_NEAR(q.first_hit(Eigen::Vector3d(0, 0, 3), Eigen::Vector3d(0, 0, -1)), 2.5, 1e-12);
  EXPECT_LT(q.first_hit(Eigen::Vector3d(0, 0, 3), Eigen::Vector3d(0, 0, 1)), 0.0);
  EXPECT_TRUE(q.segment_hits(Eigen::Vector3d(0, 0, 3), Eigen::Vector3d(0, 0, 0.4)));
  EXPECT_FALSE(q.segment_hits(Eigen::Vector3d(0, 0, 3), Eigen::Vector3d(0, 0, 0.6)));
  EXPECT_NEAR(q.signed_distance(Eigen::Vector3d(0.1, 0, 0)), -0.4, 1e-12);
  EXPECT_NEAR(q.signed_distance(Eigen::Vector3d(0.1, 0, 2)), 1.5, 1e-12);
}

// Closest points come from a custom hierarchy (not CGAL's tree): compare with brute force over
// every triangle of a real 16k-face mesh, at distances from 0 to 4 cm, inside and outside.
TEST(MeshQuery, ClosestPointEqualsBruteForceOnARenderMesh) {
  const ObjectCatalog catalog =
      ObjectCatalog::load(std::string(NBVGRASP_TEST_DATA_DIR) + "/objects/catalog.json");
  const TriangleMesh& mesh = catalog.render_mesh("006_mustard_bottle");
  const MeshQuery query(mesh);
  Rng rng = make_rng(5, "closest");
  double worst = 0.0;
  Eigen::Vector3d hint = mesh.vertices[0];
  for (int k = 0; k < 60; ++k) {
    const Eigen::Vector3d p =
        mesh.bounds().center() + Eigen::Vector3d(uniform(rng, -0.1, 0.1), uniform(rng, -0.1, 0.1),
                                                 uniform(rng, -0.14, 0.14));
    double brute = std::numeric_limits<double>::infinity();
    for (const auto& f : mesh.faces) {
      // Exact distance to one triangle, computed differently from the library: the plane projection
      // when it falls inside, else the nearest of the three edges.
      const Eigen::Vector3d a = mesh.vertices[f[0]], b = mesh.vertices[f[1]],
                            c = mesh.vertices[f[2]];
      const Eigen::Vector3d n = (b - a).cross(c - a);
      double d2 = std::numeric_limits<double>::infinity();
      if (n.squaredNorm() > 0) {
        const Eigen::Vector3d q = p - n * (n.dot(p - a) / n.squaredNorm());
        const bool in = (b - a).cross(q - a).dot(n) >= 0 && (c - b).cross(q - b).dot(n) >= 0 &&
                        (a - c).cross(q - c).dot(n) >= 0;
        if (in) d2 = (q - p).squaredNorm();
      }
      for (const auto& [s, t] : {std::pair{a, b}, std::pair{b, c}, std::pair{c, a}}) {
        const double l2 = (t - s).squaredNorm();
        const double u = l2 > 0 ? std::clamp((p - s).dot(t - s) / l2, 0.0, 1.0) : 0.0;
        d2 = std::min(d2, (s + u * (t - s) - p).squaredNorm());
      }
      brute = std::min(brute, d2);
    }
    brute = std::sqrt(brute);
    const Eigen::Vector3d cp = query.closest_point(p);
    worst = std::max(worst, std::abs((cp - p).norm() - brute));
    // A surface hint never changes the answer.
    worst = std::max(worst, std::abs((query.closest_point(p, hint) - p).norm() - brute));
    hint = cp;
  }
  EXPECT_LT(worst, 1e-12);
}

// ---------------------------------------------------------------- visibility

constexpr int kSamples = 6000;
constexpr double kTolerance = 0.02;  // ~4 standard deviations of a 6000-sample fraction

PinholeIntrinsics camera() { return PinholeIntrinsics{}; }

TEST(SampleSurface, AreaWeightedAndOnTheSurface) {
  const Eigen::Vector3d size(0.2, 0.1, 0.1);  // faces: 2 x 0.01 (x), 4 x 0.02
  const TriangleMesh box = test::make_box(size);
  Rng rng = make_rng(7, "samples");
  const auto pts = sample_surface(box, kSamples, rng);
  int on_x_faces = 0;
  double worst = 0.0;
  for (const auto& p : pts) {
    worst = std::max(worst, std::abs(box_sdf(p, 0.5 * size)));
    if (std::abs(std::abs(p.x()) - 0.1) < 1e-9) ++on_x_faces;
  }
  EXPECT_LT(worst, 1e-12);
  EXPECT_NEAR(static_cast<double>(on_x_faces) / kSamples, 0.02 / 0.1, kTolerance);
}

TEST(SampleSurface, DeterministicPerSeed) {
  const TriangleMesh s = test::make_sphere(0.05, 8, 16);
  Rng a = make_rng(1, "s"), b = make_rng(1, "s"), c = make_rng(2, "s");
  const auto pa = sample_surface(s, 50, a), pb = sample_surface(s, 50, b),
             pc = sample_surface(s, 50, c);
  EXPECT_EQ(pa, pb);
  EXPECT_NE(pa, pc);
  EXPECT_THROW(sample_surface(s, 0, a), InputError);
}

// Hand count: a cube seen face-on shows exactly one of its six faces; the other five are back faces
// hidden by the cube itself.
TEST(Visibility, CubeFaceOnIsFiveSixthsOccluded) {
  const TriangleMesh cube = test::make_box(Eigen::Vector3d::Constant(0.05));
  Pose T = Pose::Identity();
  T.translation() = Eigen::Vector3d(0.5, 0.0, 0.1);
  const SceneGeometry scene({{&cube, T}}, false);
  const Pose cam = look_at(Eigen::Vector3d(0.5, 0.0, 0.6), Eigen::Vector3d(0.5, 0.0, 0.1),
                           Eigen::Vector3d::UnitX());
  Rng rng = make_rng(3, "vis");
  VisibilityOptions o;
  o.samples = kSamples;
  const VisibilityResult r = target_visibility(scene, 0, cam, camera(), rng, o);
  EXPECT_NEAR(r.occluded_fraction(), 5.0 / 6.0, kTolerance);
  EXPECT_EQ(r.samples, kSamples);
  EXPECT_EQ(r.occluded_by_scene, 0);
  EXPECT_EQ(r.outside_frustum, 0);
  EXPECT_EQ(r.visible + r.self_occluded, kSamples);
  // Visible samples are those on the top face (and side-face samples within epsilon of its rim).
  for (std::size_t i = 0; i < r.points.size(); ++i) {
    if (std::abs(r.points[i].z() - 0.125) < 1e-9) {
      EXPECT_TRUE(r.visible_mask[i]) << i;
    }
    if (r.visible_mask[i]) {
      EXPECT_GT(r.points[i].z(), 0.125 - 1e-4) << i;
    }
  }
}

TEST(Visibility, CubeAlongItsDiagonalIsHalfOccluded) {
  const TriangleMesh cube = test::make_box(Eigen::Vector3d::Constant(0.05));
  const SceneGeometry scene({{&cube, Pose::Identity()}}, false);
  const Pose cam = look_at(Eigen::Vector3d(0.4, 0.4, 0.4), Eigen::Vector3d::Zero());
  Rng rng = make_rng(4, "vis");
  VisibilityOptions o;
  o.samples = kSamples;
  EXPECT_NEAR(target_visibility(scene, 0, cam, camera(), rng, o).occluded_fraction(), 0.5,
              kTolerance);
}

TEST(Visibility, BoxBehindALargerBoxIsFullyOccluded) {
  const TriangleMesh small = test::make_box(Eigen::Vector3d::Constant(0.04));
  const TriangleMesh large = test::make_box(Eigen::Vector3d(0.12, 0.12, 0.02));
  Pose Ts = Pose::Identity(), Tl = Pose::Identity();
  Tl.translation() = Eigen::Vector3d(0, 0, 0.1);
  const SceneGeometry scene({{&small, Ts}, {&large, Tl}}, false);
  const Pose cam =
      look_at(Eigen::Vector3d(0, 0, 0.5), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX());
  Rng rng = make_rng(5, "vis");
  VisibilityOptions o;
  o.samples = 2000;
  const VisibilityResult r = target_visibility(scene, 0, cam, camera(), rng, o);
  EXPECT_EQ(r.visible, 0);
  EXPECT_EQ(r.occluded_by_scene, o.samples);
  EXPECT_DOUBLE_EQ(r.occluded_fraction(), 1.0);
}

// A wall covering x < 0 in front of a face-on cube hides every point with x < 0 (the rays from a
// camera on the axis keep the sign of x): visible is the x > 0 half of the front face, 1/12 of the
// surface; the wall takes half of the surface, the cube's own x > 0 back faces the remaining 5/12.
TEST(Visibility, HalfCoveredFrontFaceMatchesHandCount) {
  const TriangleMesh cube = test::make_box(Eigen::Vector3d::Constant(0.05));
  const TriangleMesh wall = test::make_box(Eigen::Vector3d(0.2, 0.3, 0.01));
  Pose Tw = Pose::Identity();
  Tw.translation() = Eigen::Vector3d(-0.1, 0, 0.1);
  const SceneGeometry scene({{&cube, Pose::Identity()}, {&wall, Tw}}, false);
  const Pose cam =
      look_at(Eigen::Vector3d(0, 0, 0.4), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX());
  Rng rng = make_rng(6, "vis");
  VisibilityOptions o;
  o.samples = kSamples;
  const VisibilityResult r = target_visibility(scene, 0, cam, camera(), rng, o);
  EXPECT_NEAR(r.occluded_fraction(), 11.0 / 12.0, kTolerance);
  EXPECT_NEAR(static_cast<double>(r.occluded_by_scene) / kSamples, 0.5, kTolerance);
  EXPECT_NEAR(static_cast<double>(r.self_occluded) / kSamples, 5.0 / 12.0, kTolerance);
}

// A cube half sunk into the table, seen from above one side: visible = top face + upper half of the
// front face (1/4 of the area); below the table (bottom + lower side halves) = 1/2; the rest is
// self.
TEST(Visibility, TableHidesWhatLiesBelowIt) {
  const TriangleMesh cube = test::make_box(Eigen::Vector3d::Constant(0.1));
  const SceneGeometry scene({{&cube, Pose::Identity()}}, true, 0.0);
  const Pose cam = look_at(Eigen::Vector3d(1.0, 0, 0.5), Eigen::Vector3d::Zero());
  Rng rng = make_rng(8, "vis");
  VisibilityOptions o;
  o.samples = kSamples;
  const VisibilityResult r = target_visibility(scene, 0, cam, camera(), rng, o);
  EXPECT_NEAR(r.visible_fraction(), 0.25, kTolerance);
  EXPECT_NEAR(static_cast<double>(r.occluded_by_scene) / kSamples, 0.5, kTolerance);
  EXPECT_NEAR(static_cast<double>(r.self_occluded) / kSamples, 0.25, kTolerance);
}

TEST(Visibility, OutsideTheFrustumCountsAsOccluded) {
  const TriangleMesh cube = test::make_box(Eigen::Vector3d::Constant(0.05));
  const SceneGeometry scene({{&cube, Pose::Identity()}}, false);
  Rng rng = make_rng(9, "vis");
  // Looking away.
  const Pose away =
      look_at(Eigen::Vector3d(0, 0, 0.5), Eigen::Vector3d(0, 0, 1.0), Eigen::Vector3d::UnitX());
  const VisibilityResult r = target_visibility(scene, 0, away, camera(), rng);
  EXPECT_EQ(r.outside_frustum, r.samples);
  EXPECT_DOUBLE_EQ(r.occluded_fraction(), 1.0);
  // Beyond the far limit.
  VisibilityOptions o;
  o.far = 0.3;
  const Pose toward =
      look_at(Eigen::Vector3d(0, 0, 0.5), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX());
  EXPECT_EQ(target_visibility(scene, 0, toward, camera(), rng, o).outside_frustum, o.samples);
}

TEST(Visibility, SameSeedSameResult) {
  const TriangleMesh cube = test::make_box(Eigen::Vector3d::Constant(0.05));
  const TriangleMesh wall = test::make_box(Eigen::Vector3d(0.2, 0.3, 0.01));
  Pose Tw = Pose::Identity();
  Tw.translation() = Eigen::Vector3d(-0.1, 0, 0.1);
  const SceneGeometry scene({{&cube, Pose::Identity()}, {&wall, Tw}}, false);
  const Pose cam = look_at(Eigen::Vector3d(0.1, 0.05, 0.4), Eigen::Vector3d::Zero());
  Rng a = make_rng(11, "vis"), b = make_rng(11, "vis");
  const VisibilityResult ra = target_visibility(scene, 0, cam, camera(), a);
  const VisibilityResult rb = target_visibility(scene, 0, cam, camera(), b);
  EXPECT_EQ(ra.points, rb.points);
  EXPECT_EQ(ra.visible_mask, rb.visible_mask);
}

TEST(Visibility, RejectsBadArguments) {
  const TriangleMesh cube = test::make_box(Eigen::Vector3d::Constant(0.05));
  const SceneGeometry scene({{&cube, Pose::Identity()}}, false);
  const Pose cam =
      look_at(Eigen::Vector3d(0, 0, 0.5), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitX());
  Rng rng = make_rng(1, "vis");
  EXPECT_THROW(target_visibility(scene, 1, cam, camera(), rng), InputError);
  EXPECT_THROW(target_visibility(scene, -1, cam, camera(), rng), InputError);
  VisibilityOptions o;
  o.samples = 0;
  EXPECT_THROW(target_visibility(scene, 0, cam, camera(), rng, o), InputError);
  PinholeIntrinsics bad;
  bad.fx = -1;
  EXPECT_THROW(target_visibility(scene, 0, cam, bad, rng), InputError);
}

}  // namespace
}  // namespace nbvgrasp::eval
