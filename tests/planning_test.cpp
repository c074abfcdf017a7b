// Planning: view sampling, exact voxel traversal, rear-side information gain (eq. 2-5), policies.

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/rng.hpp"
#include "nbvgrasp/perception/semantic_grid.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"
#include "nbvgrasp/planning/information_gain.hpp"
#include "nbvgrasp/planning/policy.hpp"
#include "nbvgrasp/planning/view_sampler.hpp"
#include "nbvgrasp/planning/voxel_ray_caster.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "perception_test_scenes.hpp"

namespace nbvgrasp::planning {
namespace {

using perception::SemanticGrid;
using perception::TsdfVolume;

const Eigen::Vector3d kCenter(0.5, 0.0, 0.1);
GridSpec workspace() { return Config().grid(); }

// --- VoxelRayCaster: exact traversal against hand-computed voxel lists --------------------------

// Grid of 8 voxels of 0.125 m per side at the origin: every coordinate below is exact in binary.
GridSpec unit_grid() { return GridSpec(Eigen::Vector3d::Zero(), 1.0, 8); }

// The camera's pixel grid is irrelevant to traverse(): a tiny one keeps construction cheap.
PinholeIntrinsics tiny_camera() {
  PinholeIntrinsics K;
  K.width = K.height = 4;
  K.cx = K.cy = 1.5;
  return K;
}
VoxelRayCaster unit_caster() { return VoxelRayCaster(unit_grid(), tiny_camera(), 1, 1.0); }

std::vector<VoxelIndex> voxels(std::initializer_list<std::array<int, 3>> list) {
  std::vector<VoxelIndex> out;
  for (const auto& v : list) out.emplace_back(v[0], v[1], v[2]);
  return out;
}

// Independent oracle: every boundary-plane crossing of the ray, sorted; the voxel of the midpoint
// of each segment between consecutive crossings (inside the grid) is visited.
std::vector<VoxelIndex> oracle(const GridSpec& g, const Eigen::Vector3d& o,
                               const Eigen::Vector3d& d) {
  double t_in, t_out;
  if (!g.bounds().intersect_ray(o, d, &t_in, &t_out)) return {};
  t_in = std::max(t_in, 0.0);
  if (!(t_in < t_out)) return {};
  std::vector<double> ts{t_in, t_out};
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0) continue;
    for (int i = 0; i <= g.resolution(); ++i) {
      const double t = (g.origin()[a] + i * g.voxel_size() - o[a]) / d[a];
      if (t > t_in && t < t_out) ts.push_back(t);
    }
  }
  std::sort(ts.begin(), ts.end());
  std::vector<VoxelIndex> out;
  for (std::size_t k = 0; k + 1 < ts.size(); ++k) {
    if (ts[k + 1] - ts[k] < 1e-12) continue;
    const VoxelIndex v = g.voxel_of(o + 0.5 * (ts[k] + ts[k + 1]) * d);
    if (g.in_bounds(v) && (out.empty() || out.back() != v)) out.push_back(v);
  }
  return out;
}

TEST(VoxelRayCaster, AxisAlignedRayFromOutside) {
  const auto got =
      unit_caster().traverse(Eigen::Vector3d(-0.5, 0.3, 0.7), Eigen::Vector3d(1, 0, 0));
  std::vector<VoxelIndex> expected;
  for (int i = 0; i < 8; ++i) expected.emplace_back(i, 2, 5);
  EXPECT_EQ(got, expected);
}

TEST(VoxelRayCaster, AxisAlignedRayMovingDownEntersThroughTheUpperFace) {
  const auto got =
      unit_caster().traverse(Eigen::Vector3d(0.3, 0.7, 3.0), Eigen::Vector3d(0, 0, -2));
  std::vector<VoxelIndex> expected;
  for (int k = 7; k >= 0; --k) expected.emplace_back(2, 5, k);
  EXPECT_EQ(got, expected);
}

TEST(VoxelRayCaster, DiagonalThroughCornersVisitsOnlyTheDiagonal) {
  const auto got =
      unit_caster().traverse(Eigen::Vector3d(-0.25, -0.25, -0.25), Eigen::Vector3d(1, 1, 1));
  std::vector<VoxelIndex> expected;
  for (int i = 0; i < 8; ++i) expected.emplace_back(i, i, i);
  EXPECT_EQ(got, expected);
}

// Slope 1/2 in the xy-plane from (0.0625, 0): y crosses 0.125 at x = 0.3125 (between
// the x crossings), and so on; worked out by hand.
TEST(VoxelRayCaster, ShallowDiagonalInAPlane) {
  const auto got =
      unit_caster().traverse(Eigen::Vector3d(0.0625, 0.0, 0.5625), Eigen::Vector3d(1, 0.5, 0));
  EXPECT_EQ(got, voxels({{0, 0, 4},
                         {1, 0, 4},
                         {2, 0, 4},
                         {2, 1, 4},
                         {3, 1, 4},
                         {4, 1, 4},
                         {4, 2, 4},
                         {5, 2, 4},
                         {6, 2, 4},
                         {6, 3, 4},
                         {7, 3, 4}}));
}

TEST(VoxelRayCaster, GrazingAlongABoundaryPlaneStaysInTheVoxelAbove) {
  // y = 0.375 is the boundary between voxel rows 2 and 3: the half-open convention puts it in
  // row 3.
  const auto got =
      unit_caster().traverse(Eigen::Vector3d(-1.0, 0.375, 0.6), Eigen::Vector3d(1, 0, 0));
  std::vector<VoxelIndex> expected;
  for (int i = 0; i < 8; ++i) expected.emplace_back(i, 3, 4);
  EXPECT_EQ(got, expected);
  // Along an edge (y and z both on boundaries).
  const auto edge =
      unit_caster().traverse(Eigen::Vector3d(-1.0, 0.375, 0.5), Eigen::Vector3d(1, 0, 0));
  for (const auto& v : edge) EXPECT_EQ(v, VoxelIndex(v.x(), 3, 4));
  EXPECT_EQ(edge.size(), 8u);
  // On the lower face of the grid: inside; on the upper face: outside.
  EXPECT_EQ(
      unit_caster().traverse(Eigen::Vector3d(-1.0, 0.0, 0.6), Eigen::Vector3d(1, 0, 0)).size(), 8u);
  EXPECT_TRUE(
      unit_caster().traverse(Eigen::Vector3d(-1.0, 1.0, 0.6), Eigen::Vector3d(1, 0, 0)).empty());
}

TEST(VoxelRayCaster, RaysMissingOrPointingAwayVisitNothing) {
  EXPECT_TRUE(
      unit_caster().traverse(Eigen::Vector3d(-1, 2, 0.5), Eigen::Vector3d(1, 0, 0)).empty());
  EXPECT_TRUE(
      unit_caster().traverse(Eigen::Vector3d(-1, 0.5, 0.5), Eigen::Vector3d(-1, 0, 0)).empty());
  EXPECT_TRUE(
      unit_caster().traverse(Eigen::Vector3d(-1, -1, 0.5), Eigen::Vector3d(1, -0.1, 0)).empty());
  EXPECT_THROW(unit_caster().traverse(Eigen::Vector3d(0.5, 0.5, 0.5), Eigen::Vector3d::Zero()),
               InputError);
}

TEST(VoxelRayCaster, RayStartingInsideBeginsAtItsOwnVoxel) {
  const auto got =
      unit_caster().traverse(Eigen::Vector3d(0.3, 0.3, 0.3), Eigen::Vector3d(-1, 0, 0));
  EXPECT_EQ(got, voxels({{2, 2, 2}, {1, 2, 2}, {0, 2, 2}}));
}

TEST(VoxelRayCaster, EntryThroughASideFaceOnABoundaryDoesNotTouchTheUpperNeighbour) {
  // Enters through the y = 0 face at x = 0.5 exactly while moving toward -x: the first voxel is
  // x-index 3 (the ray is never inside index 4).
  const auto got =
      unit_caster().traverse(Eigen::Vector3d(0.75, -0.5, 0.3), Eigen::Vector3d(-0.5, 1, 0));
  EXPECT_EQ(got,
            oracle(unit_grid(), Eigen::Vector3d(0.75, -0.5, 0.3), Eigen::Vector3d(-0.5, 1, 0)));
  ASSERT_FALSE(got.empty());
  EXPECT_EQ(got.front(), VoxelIndex(3, 0, 2));
}

TEST(VoxelRayCaster, RandomRaysMatchTheCrossingOracle) {
  const GridSpec g = workspace();
  const VoxelRayCaster caster(g, PinholeIntrinsics(), 0, 0.45);
  Rng rng = make_rng(5, "rays");
  int nonempty = 0;
  for (int n = 0; n < 500; ++n) {
    const Eigen::Vector3d o(uniform(rng, 0.0, 1.0), uniform(rng, -0.5, 0.5),
                            uniform(rng, -0.4, 0.6));
    const Eigen::Vector3d target =
        g.origin() + Eigen::Vector3d(uniform(rng), uniform(rng), uniform(rng)) * g.size();
    const Eigen::Vector3d d = target - o;
    const auto got = caster.traverse(o, d);
    EXPECT_EQ(got, oracle(g, o, d)) << "ray " << n;
    // Consecutive voxels are face neighbours (no corner-cutting in general position).
    for (std::size_t k = 1; k < got.size(); ++k)
      EXPECT_EQ((got[k] - got[k - 1]).cwiseAbs().sum(), 1);
    nonempty += !got.empty();
  }
  EXPECT_GT(nonempty, 400);
}

TEST(VoxelRayCaster, AutomaticStrideGivesAboutOneRayPerVoxelAtTheWorkingDistance) {
  const PinholeIntrinsics K;
  // 7.5 mm voxels, fx = 384.2, R_s = 0.45: 6.4 px per voxel -> stride 7 (8.2 mm spacing).
  EXPECT_EQ(VoxelRayCaster::auto_stride(workspace(), K, 0.45), 7);
  const VoxelRayCaster caster(workspace(), K, 0, 0.45);
  EXPECT_EQ(caster.stride(), 7);
  EXPECT_GE(caster.stride() * 0.45 / K.fx, workspace().voxel_size());
  EXPECT_LT((caster.stride() - 1) * 0.45 / K.fx, workspace().voxel_size());
  // u = 3, 10, ..., 633 (91 columns); v = 3, ..., 479 (69 rows).
  EXPECT_EQ(caster.camera_rays().size(), 91u * 69u);
  EXPECT_DOUBLE_EQ(caster.ray_pixels().front().x(), 3.0);
  for (const auto& r : caster.camera_rays()) EXPECT_NEAR(r.norm(), 1.0, 1e-12);
  EXPECT_EQ(VoxelRayCaster(workspace(), K, 1, 0.45).camera_rays().size(), 640u * 480u);
}

// --- information gain on hand-built maps ------------------------------------------------------

// A wall x in [0.5, 0.6] filling W's y and z, integrated once from the front (camera at x = 0.05
// looking along +x): free space in front is observed positive, the 3 cm band behind the face
// (voxel centres 0.50375 .. 0.52625, 4 layers) negative, everything behind it unobserved.
struct WallMap {
  TsdfVolume tsdf{workspace(), 0.03};
  Pose front = look_at(Eigen::Vector3d(0.05, 0.0, 0.1), kCenter);
  Pose behind = look_at(Eigen::Vector3d(0.95, 0.0, 0.1), kCenter);
  WallMap() {
    test::AnalyticScene scene;
    scene.shapes.push_back(
        test::box(Eigen::Vector3d(0.55, 0.0, 0.1), Eigen::Vector3d(0.05, 1.0, 1.0)));
    tsdf.integrate(scene.render(PinholeIntrinsics(), front));
  }
  std::int64_t negative_count() const {
    std::int64_t n = 0;
    for (std::size_t i = 0; i < tsdf.values().size(); ++i)
      n += tsdf.weights()[i] > 0 && tsdf.values()[i] < 0;
    return n;
  }
};

// Stride 2: 2.3 mm between rays at 0.45 m, dense enough that every voxel of the band is pierced.
InformationGainOptions dense_rays() {
  InformationGainOptions o;
  o.ray_stride_px = 2;
  return o;
}

const WallMap& wall() {
  static const WallMap m;
  return m;
}

TEST(InformationGain, WallMapHasTheExpectedBands) {
  const WallMap& m = wall();
  EXPECT_EQ(m.negative_count(), 4 * 40 * 40);
  EXPECT_LT(m.tsdf.value(VoxelIndex(20, 5, 5)), 0.0f);
  EXPECT_GT(m.tsdf.value(VoxelIndex(19, 5, 5)), 0.0f);
  EXPECT_FALSE(m.tsdf.observed(VoxelIndex(24, 5, 5)));
}

TEST(InformationGain, SlabSeenFromTheFrontGivesZeroFromTheFront) {
  const WallMap& m = wall();
  InformationGain ig(workspace(), PinholeIntrinsics(), dense_rays());
  ig.set_map(m.tsdf);
  const ViewGain g = ig.evaluate(ig.visible_set(m.front), workspace().full_box(), 0.5);
  EXPECT_EQ(g.counted, 0);
  EXPECT_EQ(g.geometric, 0.0);
  EXPECT_EQ(g.combined, 0.0);
}

TEST(InformationGain, SlabSeenFromTheFrontGivesTheExactRearCountFromBehind) {
  const WallMap& m = wall();
  InformationGain ig(workspace(), PinholeIntrinsics(), dense_rays());
  ig.set_map(m.tsdf);
  const VisibleSet vs = ig.visible_set(m.behind);
  const ViewGain g = ig.evaluate(vs, VoxelBox(), 0.0);
  EXPECT_EQ(g.counted, m.negative_count());
  EXPECT_DOUBLE_EQ(g.geometric, 6400.0 / 64000.0);
  // Only voxels that can carry gain are recorded: here exactly the band.
  EXPECT_EQ(vs.voxels.size(), 6400u);
}

TEST(InformationGain, EachVoxelCountsOncePerView) {
  const WallMap& m = wall();
  InformationGain ig(workspace(), PinholeIntrinsics(), dense_rays());
  ig.set_map(m.tsdf);
  const VisibleSet vs = ig.visible_set(m.behind);
  const std::set<std::uint32_t> unique(vs.voxels.begin(), vs.voxels.end());
  EXPECT_EQ(unique.size(), vs.voxels.size());
  EXPECT_GT(vs.voxel_steps, static_cast<std::int64_t>(vs.voxels.size()));  // rays overlap
}

TEST(InformationGain, CountingUnobservedVoxelsAddsTheUnseenBack) {
  const WallMap& m = wall();
  InformationGainOptions o = dense_rays();
  o.count_unobserved = true;
  InformationGain ig(workspace(), PinholeIntrinsics(), o);
  ig.set_map(m.tsdf);
  // Layers 24..39 are unobserved: 16 x 1600 voxels, plus the 6400 rear-side voxels. From behind the
  // rays cross the unobserved back, the band, the surface (negative to positive: not a stop) and
  // the free space, so they reach all of them.
  EXPECT_EQ(ig.evaluate(ig.visible_set(m.behind), VoxelBox(), 0.0).counted, 25600 + 6400);
  EXPECT_EQ(ig.evaluate(ig.visible_set(m.front), VoxelBox(), 0.0).counted, 0);
}

TEST(InformationGain, BoxNormalisationAndAlphaLimits) {
  const WallMap& m = wall();
  InformationGain ig(workspace(), PinholeIntrinsics(), dense_rays());
  ig.set_map(m.tsdf);
  const VisibleSet vs = ig.visible_set(m.behind);
  VoxelBox box;  // x 18..25 covers the 4 band layers 20..23 and 4 others; 10 x 10 in y, z
  box.lo = VoxelIndex(18, 0, 0);
  box.hi = VoxelIndex(25, 9, 9);
  const ViewGain g0 = ig.evaluate(vs, box, 0.0);
  const ViewGain g1 = ig.evaluate(vs, box, 1.0);
  const ViewGain gh = ig.evaluate(vs, box, 0.3);
  EXPECT_EQ(g1.counted_in_box, 400);
  EXPECT_DOUBLE_EQ(g1.semantic, 400.0 / 800.0);
  EXPECT_DOUBLE_EQ(g0.combined, g0.geometric);
  EXPECT_DOUBLE_EQ(g1.combined, g1.semantic);
  EXPECT_DOUBLE_EQ(gh.combined, 0.7 * gh.geometric + 0.3 * gh.semantic);
  EXPECT_THROW(ig.evaluate(vs, box, 1.5), InputError);
}

TEST(InformationGain, EmptyBoxGivesZeroSemanticGain) {
  const WallMap& m = wall();
  InformationGain ig(workspace(), PinholeIntrinsics(), dense_rays());
  ig.set_map(m.tsdf);
  const ViewGain g = ig.evaluate(ig.visible_set(m.behind), VoxelBox(), 0.5);
  EXPECT_EQ(g.semantic, 0.0);
  EXPECT_EQ(g.counted_in_box, 0);
  // Eq. 4 with B_t empty reduces to G_g (paper section 2.2.3), whatever alpha.
  EXPECT_DOUBLE_EQ(g.combined, g.geometric);
  EXPECT_DOUBLE_EQ(ig.evaluate(ig.visible_set(m.behind), VoxelBox(), 1.0).combined, g.geometric);
}

TEST(InformationGain, UnobservedMapHasNoRearSideGain) {
  const TsdfVolume empty(workspace(), 0.03);
  InformationGain ig(workspace(), PinholeIntrinsics());
  const GainResult r =
      ig.evaluate_views(empty, {wall().behind, wall().front}, workspace().full_box(), 0.5);
  ASSERT_EQ(r.gains.size(), 2u);
  EXPECT_EQ(r.gains[0].counted, 0);
  EXPECT_EQ(r.best, 0);  // all equal: the lowest index
}

TEST(InformationGain, ArgmaxBreaksTiesTowardTheLowestIndex) {
  std::vector<ViewGain> g(4);
  g[1].combined = 0.5;
  g[3].combined = 0.5;
  EXPECT_EQ(argmax_combined(g), 1);
  EXPECT_EQ(argmax_combined({}), -1);
}

TEST(InformationGain, RejectsAMapOnAnotherGrid) {
  const TsdfVolume other(GridSpec(Eigen::Vector3d::Zero(), 0.3, 40), 0.03);
  InformationGain ig(workspace(), PinholeIntrinsics());
  EXPECT_THROW(ig.set_map(other), InputError);
  InformationGain fresh(workspace(), PinholeIntrinsics());
  EXPECT_THROW(fresh.visible_set(wall().behind), InputError);
}

TEST(InformationGain, DefaultRaysStillFindMostOfTheBand) {
  const WallMap& m = wall();
  InformationGain ig(workspace(), PinholeIntrinsics());  // stride 7
  ig.set_map(m.tsdf);
  const ViewGain g = ig.evaluate(ig.visible_set(m.behind), VoxelBox(), 0.0);
  EXPECT_GT(g.counted, 0.9 * 6400);
  EXPECT_LE(g.counted, 6400);
}

// --- ray cache: remembered traversals give the casts' results ---------------------------------

std::vector<Pose> ring_of_views() {
  std::vector<Pose> v;
  for (double az = -180; az < 180; az += 45)
    for (double el : {25.0, 55.0})
      v.push_back(hemisphere_view(kCenter, 0.45, deg_to_rad(az), deg_to_rad(el)));
  v.push_back(look_at(Eigen::Vector3d(0.05, 0.0, 0.1), kCenter));  // the wall's front and back
  v.push_back(look_at(Eigen::Vector3d(0.95, 0.0, 0.1), kCenter));
  return v;
}

// Maps in the order a trial could meet them, and back: a wall seen from the front (rays from the
// front stop at it: the cache keeps those rays' prefixes), two views of a box and a mug, then
// nothing seen (rays the wall stopped now run on to the grid exit) and the wall again.
std::vector<TsdfVolume> map_sequence(const GridSpec& grid) {
  std::vector<TsdfVolume> maps;
  test::AnalyticScene wall_scene;
  wall_scene.shapes.push_back(
      test::box(Eigen::Vector3d(0.55, 0.0, 0.1), Eigen::Vector3d(0.05, 1.0, 1.0)));
  maps.emplace_back(grid, 0.03);
  maps.back().integrate(wall_scene.render(PinholeIntrinsics(), ring_of_views()[16]));
  test::AnalyticScene objects;
  objects.table = true;
  objects.shapes.push_back(
      test::box(Eigen::Vector3d(0.50, -0.08, 0.08), Eigen::Vector3d(0.10, 0.06, 0.08)));
  objects.shapes.push_back(
      test::box(Eigen::Vector3d(0.49, 0.07, 0.035), Eigen::Vector3d(0.04, 0.03, 0.035)));
  maps.emplace_back(grid, 0.03);
  maps.back().integrate(
      objects.render(PinholeIntrinsics(), hemisphere_view(kCenter, 0.45, M_PI, 0.7)));
  maps.push_back(maps.back());
  maps.back().integrate(
      objects.render(PinholeIntrinsics(), hemisphere_view(kCenter, 0.45, 0.5, 0.9)));
  maps.emplace_back(grid, 0.03);
  maps.push_back(maps[0]);
  return maps;
}

void expect_cache_matches_casting(const GridSpec& grid, bool count_unobserved) {
  InformationGainOptions with_cache;
  with_cache.count_unobserved = count_unobserved;
  InformationGainOptions without = with_cache;
  without.ray_cache_bytes = 0;
  InformationGain cached(grid, PinholeIntrinsics(), with_cache);
  const std::vector<Pose> views = ring_of_views();
  int map_index = 0;
  for (const TsdfVolume& map : map_sequence(grid)) {
    InformationGain cast(grid, PinholeIntrinsics(), without);
    cached.set_map(map);
    cast.set_map(map);
    for (std::size_t v = 0; v < views.size(); ++v) {
      const VisibleSet a = cached.visible_set(views[v]);
      const VisibleSet b = cast.visible_set(views[v]);
      ASSERT_EQ(a.voxels, b.voxels) << "map " << map_index << ", view " << v;
      ASSERT_EQ(a.voxel_steps, b.voxel_steps) << "map " << map_index << ", view " << v;
      ASSERT_EQ(a.rays, b.rays) << "map " << map_index << ", view " << v;
    }
    EXPECT_EQ(cast.cached_views(), 0u);
    ++map_index;
  }
  EXPECT_EQ(cached.cached_views(), views.size());
  EXPECT_GT(cached.cached_bytes(), 0u);
}

TEST(InformationGainRayCache, GivesTheCastsVisibleSetsAsTheMapChanges) {
  expect_cache_matches_casting(workspace(), false);
}

TEST(InformationGainRayCache, GivesTheCastsVisibleSetsCountingUnobserved) {
  expect_cache_matches_casting(workspace(), true);
}

// 48^3 voxels: more than 2^16, so the cache keeps 32-bit indices.
TEST(InformationGainRayCache, GivesTheCastsVisibleSetsOnALargeGrid) {
  const GridSpec g = workspace();
  expect_cache_matches_casting(GridSpec(g.origin(), g.size(), 48), false);
}

TEST(InformationGainRayCache, StaysWithinItsBudgetAndCanBeCleared) {
  const WallMap& m = wall();
  const std::vector<Pose> views = ring_of_views();
  InformationGainOptions off;
  off.ray_cache_bytes = 0;
  InformationGain uncached(workspace(), PinholeIntrinsics(), off);
  InformationGainOptions small;
  small.ray_cache_bytes = std::size_t{2} << 20;  // a few of the 18 poses (about 0.2 MiB each)
  InformationGain ig(workspace(), PinholeIntrinsics(), small);
  uncached.set_map(m.tsdf);
  ig.set_map(m.tsdf);
  for (int pass = 0; pass < 2; ++pass)
    for (const Pose& T : views) EXPECT_EQ(ig.visible_set(T).voxels, uncached.visible_set(T).voxels);
  EXPECT_EQ(uncached.cached_views(), 0u);
  EXPECT_GE(ig.cached_views(), 1u);
  EXPECT_LT(ig.cached_views(), views.size());
  EXPECT_LE(ig.cached_bytes(), small.ray_cache_bytes);
  ig.clear_ray_cache();
  EXPECT_EQ(ig.cached_views(), 0u);
  EXPECT_EQ(ig.cached_bytes(), 0u);
  EXPECT_EQ(ig.visible_set(m.behind).voxels, uncached.visible_set(m.behind).voxels);
}

// --- semantic vs geometric ----------------------------------------------------------------------

// A large box on the -y side and a small target ("mug") on the +y side of a table, integrated from
// the robot side (azimuth 180, elevation 40) with the target's mask detected, so B_t covers the
// part of the mug seen so far. Candidates: a ring of views over the hemisphere. The large box
// leaves the most rear-side voxels, seen from behind it (-y, far side); the mug's rear side is seen
// from the +y far side.
struct TwoObjectMap {
  TsdfVolume tsdf{workspace(), 0.03};
  SemanticGrid semantic{workspace()};
  std::vector<ViewCandidate> candidates;
  TwoObjectMap() {
    test::AnalyticScene scene;
    scene.table = true;
    scene.shapes.push_back(
        test::box(Eigen::Vector3d(0.50, -0.08, 0.08), Eigen::Vector3d(0.10, 0.06, 0.08), "box"));
    scene.shapes.push_back(
        test::box(Eigen::Vector3d(0.49, 0.07, 0.035), Eigen::Vector3d(0.04, 0.03, 0.035), "mug"));
    const Pose v0 = hemisphere_view(kCenter, 0.45, M_PI, deg_to_rad(40));
    const perception::Observation obs = scene.render(PinholeIntrinsics(), v0);
    tsdf.integrate(obs);
    perception::Detection det;
    det.class_name = "mug";
    det.confidence = 1.0;
    det.mask = Mask(obs.depth.width, obs.depth.height, 0);
    for (std::size_t i = 0; i < det.mask.data.size(); ++i)
      det.mask.data[i] = obs.instance.data[i] == 3;
    semantic.integrate(obs, {det}, 0.3);
    for (double az = -180; az < 180; az += 20)
      for (double el : {20.0, 35.0, 50.0, 65.0}) {
        ViewCandidate c;
        c.T_world_camera = hemisphere_view(kCenter, 0.45, deg_to_rad(az), deg_to_rad(el));
        c.azimuth = deg_to_rad(az);
        c.elevation = deg_to_rad(el);
        c.index = static_cast<int>(candidates.size());
        candidates.push_back(c);
      }
  }
  std::vector<Pose> views() const {
    std::vector<Pose> v;
    for (const auto& c : candidates) v.push_back(c.T_world_camera);
    return v;
  }
  double side(int candidate) const {
    return candidates[candidate].T_world_camera.translation().y();
  }
};

const TwoObjectMap& two_objects() {
  static const TwoObjectMap m;
  return m;
}

TEST(SemanticVersusGeometric, GeometricPrefersTheOccluderSideSemanticTheTargetSide) {
  const TwoObjectMap& m = two_objects();
  const VoxelBox bt = m.semantic.bounding_box("mug");
  ASSERT_FALSE(bt.empty());
  InformationGain ig(workspace(), PinholeIntrinsics());
  const GainResult geo = ig.evaluate_views(m.tsdf, m.views(), bt, 0.0);
  const GainResult sem = ig.evaluate_views(m.tsdf, m.views(), bt, 0.5);
  ASSERT_GE(geo.best, 0);
  ASSERT_GE(sem.best, 0);
  EXPECT_LT(m.side(geo.best), 0.0);  // toward the large box
  EXPECT_GT(m.side(sem.best), 0.0);  // toward the partly seen target
  EXPECT_GT(sem.gains[sem.best].counted_in_box, sem.gains[geo.best].counted_in_box);
  EXPECT_GT(geo.gains[geo.best].counted, geo.gains[sem.best].counted);
}

// --- view sampler ---------------------------------------------------------------------------

const robot::PandaModel& panda() {
  static const robot::PandaModel model = robot::PandaModel::load_default();
  return model;
}

CameraIk panda_ik() {
  return [](const Pose& T, const Joints& seed) {
    return panda().solve_ik(T, robot::Frame::kCamera, seed);
  };
}

ViewSampler default_sampler() {
  return ViewSampler(ViewSamplerOptions::from_config(Config()), panda_ik());
}

TEST(ViewSampler, FibonacciDirectionsCoverTheCapEvenly) {
  const auto dirs = default_sampler().directions();
  ASSERT_EQ(dirs.size(), 64u);
  const double z_min = std::sin(deg_to_rad(20.0));
  double z_sum = 0.0;
  for (std::size_t k = 0; k < dirs.size(); ++k) {
    EXPECT_GE(dirs[k].second, deg_to_rad(20.0));
    EXPECT_LE(dirs[k].second, M_PI / 2);
    EXPECT_NEAR(std::sin(dirs[k].second), z_min + (1 - z_min) * (k + 0.5) / 64, 1e-12);
    z_sum += std::sin(dirs[k].second);
    if (k > 0) {
      const double step = std::remainder(dirs[k].first - dirs[k - 1].first, 2 * M_PI);
      EXPECT_NEAR(std::abs(step), M_PI * (3 - std::sqrt(5.0)), 1e-9);  // the golden angle
    }
  }
  EXPECT_NEAR(z_sum / 64, 0.5 * (z_min + 1), 1e-12);  // equal area: mean height of the cap
}

TEST(ViewSampler, CandidatesAreReachableAndLookAtTheCentre) {
  const Joints current = panda().ready();
  const auto candidates = default_sampler().sample(current);
  EXPECT_GE(candidates.size(), 20u);
  EXPECT_LT(candidates.size(), 64u);  // far-side and low robot-side views are out of reach
  int last = -1;
  for (const ViewCandidate& c : candidates) {
    EXPECT_GT(c.index, last);
    last = c.index;
    const Eigen::Vector3d p = c.T_world_camera.translation();
    EXPECT_NEAR((p - kCenter).norm(), 0.45, 1e-9);
    EXPECT_LT((c.T_world_camera.linear().col(2) - (kCenter - p).normalized()).norm(), 1e-9);
    EXPECT_GE(c.elevation, deg_to_rad(20.0));
    const Pose reached = panda().forward(c.q, robot::Frame::kCamera);
    EXPECT_LT(translation_distance(reached, c.T_world_camera), 1e-4);
    EXPECT_LT(rotation_distance(reached, c.T_world_camera), 1e-3);
    EXPECT_TRUE(panda().within_limits(c.q));
  }
}

TEST(ViewSampler, KeepsTheRollWhoseSolutionIsNearestToTheCurrentConfiguration) {
  const ViewSampler sampler = default_sampler();
  const Joints current = panda().ready();
  const auto candidates = sampler.sample(current);
  ASSERT_FALSE(candidates.empty());
  for (std::size_t k = 0; k < candidates.size(); k += 5) {
    const ViewCandidate& c = candidates[k];
    const double chosen = (c.q - current).norm();
    for (double roll_deg : sampler.options().rolls_deg) {
      Pose T = hemisphere_view(kCenter, 0.45, c.azimuth, c.elevation);
      T.linear() =
          T.linear() *
          Eigen::AngleAxisd(deg_to_rad(roll_deg), Eigen::Vector3d::UnitZ()).toRotationMatrix();
      if (const auto q = panda().solve_ik(T, robot::Frame::kCamera, current)) {
        EXPECT_LE(chosen, (*q - current).norm() + 1e-12);
      }
    }
  }
}

TEST(ViewSampler, IsDeterministic) {
  const auto a = default_sampler().sample(panda().ready());
  const auto b = default_sampler().sample(panda().ready());
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    EXPECT_EQ(a[k].index, b[k].index);
    EXPECT_EQ(a[k].q, b[k].q);
    EXPECT_EQ(a[k].T_world_camera.matrix(), b[k].T_world_camera.matrix());
  }
}

TEST(ViewSampler, TopViewLooksStraightDown) {
  const ViewCandidate top = default_sampler().top_view(panda().ready());
  EXPECT_EQ(top.index, -2);
  EXPECT_NEAR(top.elevation, M_PI / 2, 1e-12);
  EXPECT_LT((top.T_world_camera.translation() - (kCenter + Eigen::Vector3d(0, 0, 0.45))).norm(),
            1e-9);
  EXPECT_LT((top.T_world_camera.linear().col(2) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-9);
}

// Azimuth 180 (robot side) at elevation 40 would put the wrist next to the shoulder: out of the
// Panda's reach for every roll. The initial view is raised until the arm reaches it.
TEST(ViewSampler, InitialViewIsRaisedUntilReachable) {
  const ViewSampler sampler = default_sampler();
  EXPECT_FALSE(sampler.view(M_PI, deg_to_rad(40), panda().ready()));
  const ViewCandidate initial = sampler.initial_view(panda().ready());
  EXPECT_EQ(initial.index, -1);
  EXPECT_NEAR(initial.azimuth, M_PI, 1e-12);
  EXPECT_GT(initial.elevation, deg_to_rad(40));
  EXPECT_LT(initial.elevation, deg_to_rad(60));
  EXPECT_FALSE(sampler.view(M_PI, initial.elevation - deg_to_rad(2.0), panda().ready()));
  ViewSamplerOptions strict = ViewSamplerOptions::from_config(Config());
  strict.fixed_view_elevation_step_deg = 0.0;
  EXPECT_THROW(ViewSampler(strict, panda_ik()).initial_view(panda().ready()), InfeasibleError);
}

TEST(ViewSampler, UnreachableEverywhereGivesNoCandidates) {
  const ViewSampler never(ViewSamplerOptions(),
                          [](const Pose&, const Joints&) { return std::optional<Joints>(); });
  EXPECT_TRUE(never.sample(Joints::Zero()).empty());
  EXPECT_THROW(never.top_view(Joints::Zero()), InfeasibleError);
  EXPECT_THROW(never.initial_view(Joints::Zero()), InfeasibleError);
}

TEST(ViewSampler, RejectsBadOptions) {
  ViewSamplerOptions o;
  o.radius = -1.0;
  EXPECT_THROW(ViewSampler(o, panda_ik()), ConfigError);
  o = ViewSamplerOptions();
  o.count = 0;
  EXPECT_THROW(ViewSampler(o, panda_ik()), ConfigError);
  EXPECT_THROW(ViewSampler(ViewSamplerOptions(), CameraIk()), InputError);
}

// --- policies -----------------------------------------------------------------------------------

struct PolicyFixture : ::testing::Test {
  void SetUp() override { register_builtin_policies(); }
  Config config;
};

TEST_F(PolicyFixture, BuiltinsAreRegisteredByName) {
  const auto names = policy_names();
  for (const char* n : {"initial", "top", "random", "geometric-bbox", "semantic"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  for (const auto& n : names) EXPECT_EQ(make_policy(n, config)->name(), n);
}

TEST_F(PolicyFixture, UnknownNameListsTheKnownOnes) {
  try {
    make_policy("oracle-nbv", config);
    FAIL();
  } catch (const NotFoundError& e) {
    EXPECT_NE(std::string(e.what()).find("oracle-nbv"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("semantic"), std::string::npos);
  }
}

TEST_F(PolicyFixture, SingleViewBaselinesStop) {
  const TwoObjectMap& m = two_objects();
  Rng rng = make_rng(1, "policy");
  PolicyContext ctx(m.tsdf, m.semantic, m.candidates, rng);
  ctx.views_so_far = 1;
  for (const char* n : {"initial", "top"}) {
    auto p = make_policy(n, config);
    EXPECT_TRUE(p->single_view());
    EXPECT_TRUE(p->next_view(ctx).stop);
  }
  EXPECT_EQ(make_policy("initial", config)->start_view(), StartView::kInitial);
  EXPECT_EQ(make_policy("top", config)->start_view(), StartView::kTop);
  EXPECT_FALSE(make_policy("semantic", config)->single_view());
}

std::vector<int> random_choices(std::uint64_t seed, const PolicyContext& base, int n) {
  Rng rng = make_rng(seed, "policy");
  PolicyContext ctx(base.tsdf, base.semantic, base.candidates, rng);
  auto p = make_policy("random", Config());
  std::vector<int> out;
  for (int k = 0; k < n; ++k) out.push_back(p->next_view(ctx).candidate);
  return out;
}

TEST_F(PolicyFixture, RandomIsDeterministicUnderASeedAndUniform) {
  const TwoObjectMap& m = two_objects();
  Rng unused = make_rng(0, "x");
  const PolicyContext base(m.tsdf, m.semantic, m.candidates, unused);
  EXPECT_EQ(random_choices(7, base, 50), random_choices(7, base, 50));
  EXPECT_NE(random_choices(7, base, 50), random_choices(8, base, 50));
  const auto draws = random_choices(9, base, 7200);
  std::vector<int> counts(m.candidates.size(), 0);
  for (int c : draws) {
    ASSERT_GE(c, 0);
    ASSERT_LT(c, static_cast<int>(m.candidates.size()));
    ++counts[c];
  }
  // 72 candidates, 100 expected each: chi-square with 71 dof stays below 120 with p > 0.999.
  double chi2 = 0.0;
  for (int n : counts) chi2 += (n - 100.0) * (n - 100.0) / 100.0;
  EXPECT_LT(chi2, 120.0);
}

TEST_F(PolicyFixture, NbvPoliciesStopWithoutCandidates) {
  const TwoObjectMap& m = two_objects();
  const std::vector<ViewCandidate> none;
  Rng rng = make_rng(1, "policy");
  PolicyContext ctx(m.tsdf, m.semantic, none, rng);
  ctx.given_box = workspace().full_box();
  for (const char* n : {"random", "semantic", "geometric-bbox"})
    EXPECT_TRUE(make_policy(n, config)->next_view(ctx).stop) << n;
}

TEST_F(PolicyFixture, SemanticPolicyPicksTheTargetSideAndReportsGains) {
  const TwoObjectMap& m = two_objects();
  Rng rng = make_rng(1, "policy");
  PolicyContext ctx(m.tsdf, m.semantic, m.candidates, rng);
  ctx.target_class = "mug";
  const PolicyDecision d = make_policy("semantic", config)->next_view(ctx);
  ASSERT_FALSE(d.stop);
  ASSERT_EQ(d.gains.size(), m.candidates.size());
  EXPECT_GT(m.side(d.candidate), 0.0);
  EXPECT_EQ(d.candidate, argmax_combined(d.gains));
  for (const auto& g : d.gains) EXPECT_DOUBLE_EQ(g.combined, 0.5 * g.geometric + 0.5 * g.semantic);
}

TEST_F(PolicyFixture, SemanticAlphaZeroIsGeometricAndAlphaOneIsSemanticOnly) {
  const TwoObjectMap& m = two_objects();
  Rng rng = make_rng(1, "policy");
  PolicyContext ctx(m.tsdf, m.semantic, m.candidates, rng);
  ctx.target_class = "mug";
  config.planner.alpha = 0.0;
  const PolicyDecision geo = make_policy("semantic", config)->next_view(ctx);
  for (const auto& g : geo.gains) EXPECT_DOUBLE_EQ(g.combined, g.geometric);
  EXPECT_LT(m.side(geo.candidate), 0.0);
  config.planner.alpha = 1.0;
  const PolicyDecision sem = make_policy("semantic", config)->next_view(ctx);
  for (const auto& g : sem.gains) EXPECT_DOUBLE_EQ(g.combined, g.semantic);
  EXPECT_GT(m.side(sem.candidate), 0.0);
}

TEST_F(PolicyFixture, SemanticWithEmptyBoxFallsBackToTheGeometricTerm) {
  const TwoObjectMap& m = two_objects();
  const SemanticGrid nothing(workspace());
  Rng rng = make_rng(1, "policy");
  PolicyContext ctx(m.tsdf, nothing, m.candidates, rng);
  ctx.target_class = "mug";
  const PolicyDecision d = make_policy("semantic", config)->next_view(ctx);
  for (const auto& g : d.gains) {
    EXPECT_EQ(g.semantic, 0.0);
    EXPECT_DOUBLE_EQ(g.combined, g.geometric);
  }
  EXPECT_LT(m.side(d.candidate), 0.0);
  // An unknown class has an empty box as well.
  PolicyContext other(m.tsdf, m.semantic, m.candidates, rng);
  other.target_class = "teapot";
  for (const auto& g : make_policy("semantic", config)->next_view(other).gains)
    EXPECT_EQ(g.semantic, 0.0);
}

TEST_F(PolicyFixture, AlphaOneWithoutDetectionPicksTheSameViewAsAlphaZero) {
  // With no target voxel G reduces to G_g, so alpha = 1 must not score every candidate 0 and sweep
  // the list in index order.
  const TwoObjectMap& m = two_objects();
  const SemanticGrid nothing(workspace());
  Rng rng = make_rng(1, "policy");
  PolicyContext ctx(m.tsdf, nothing, m.candidates, rng);
  ctx.target_class = "mug";
  config.planner.alpha = 0.0;
  const PolicyDecision geo = make_policy("semantic", config)->next_view(ctx);
  config.planner.alpha = 1.0;
  const PolicyDecision sem = make_policy("semantic", config)->next_view(ctx);
  EXPECT_EQ(sem.candidate, geo.candidate);
  EXPECT_GT(sem.gains[static_cast<std::size_t>(sem.candidate)].combined, 0.0);
}

TEST_F(PolicyFixture, GeometricBboxCountsOnlyInsideTheGivenBox) {
  const TwoObjectMap& m = two_objects();
  Rng rng = make_rng(1, "policy");
  PolicyContext ctx(m.tsdf, m.semantic, m.candidates, rng);
  auto p = make_policy("geometric-bbox", config);
  EXPECT_TRUE(p->needs_given_box());
  EXPECT_THROW(p->next_view(ctx), InputError);
  // Ground-truth box of the mug: x 0.45..0.53, y 0.04..0.10, z 0..0.07.
  VoxelBox gt;
  gt.lo = workspace().voxel_of(Eigen::Vector3d(0.45, 0.04, 0.0));
  gt.hi = workspace().voxel_of(Eigen::Vector3d(0.53 - 1e-9, 0.10 - 1e-9, 0.07 - 1e-9));
  ctx.given_box = gt;
  const PolicyDecision d = p->next_view(ctx);
  ASSERT_FALSE(d.stop);
  EXPECT_GT(m.side(d.candidate), 0.0);
  InformationGain ig(workspace(), PinholeIntrinsics());
  const GainResult ref = ig.evaluate_views(m.tsdf, m.views(), gt, 1.0);
  ASSERT_EQ(ref.gains.size(), d.gains.size());
  for (std::size_t i = 0; i < d.gains.size(); ++i)
    EXPECT_DOUBLE_EQ(d.gains[i].combined, ref.gains[i].combined);
  EXPECT_EQ(d.candidate, ref.best);
  // A box reaching outside W is clipped to the grid.
  VoxelBox wide = gt;
  wide.lo.x() = -10;
  ctx.given_box = wide;
  VoxelBox clipped = wide;
  clipped.lo.x() = 0;
  const GainResult ref_clipped = ig.evaluate_views(m.tsdf, m.views(), clipped, 1.0);
  EXPECT_DOUBLE_EQ(p->next_view(ctx).gains[0].combined, ref_clipped.gains[0].combined);
}

TEST_F(PolicyFixture, PoliciesAreDeterministic) {
  const TwoObjectMap& m = two_objects();
  Rng r1 = make_rng(3, "policy"), r2 = make_rng(3, "policy");
  PolicyContext a(m.tsdf, m.semantic, m.candidates, r1), b(m.tsdf, m.semantic, m.candidates, r2);
  a.target_class = b.target_class = "mug";
  const auto da = make_policy("semantic", config)->next_view(a);
  const auto db = make_policy("semantic", config)->next_view(b);
  EXPECT_EQ(da.candidate, db.candidate);
  for (std::size_t i = 0; i < da.gains.size(); ++i)
    EXPECT_EQ(da.gains[i].combined, db.gains[i].combined);
}

}  // namespace
}  // namespace nbvgrasp::planning
