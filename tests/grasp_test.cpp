// Tests of the grasp module: the analytic antipodal detector on TSDF maps integrated from exact
// analytic depth images (per-pixel ray casts against boxes and cylinders on the table plane z = 0)
// and from rendered views of a YCB scene, the registry,
// the semantic grasp filter (eq. 6) and the stability window.

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "nbvgrasp/core/aabb.hpp"
#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/grasp/antipodal_detector.hpp"
#include "nbvgrasp/grasp/grasp.hpp"
#include "nbvgrasp/grasp/grasp_detector.hpp"
#include "nbvgrasp/grasp/grasp_features.hpp"
#include "nbvgrasp/grasp/grasp_filter.hpp"
#include "nbvgrasp/grasp/grasp_quality_model.hpp"
#include "nbvgrasp/grasp/learned_detector.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"
#include "nbvgrasp/sim/rgbd_renderer.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::grasp {
namespace {

using Eigen::Vector3d;

// ---------------------------------------------------------------------------------------------------
// Analytic scenes: axis-aligned boxes and vertical cylinders resting on the infinite table plane z
// = 0.

// Vertical cylinder standing on the table: axis through (x, y), radius r, height h.
struct Cylinder {
  double x, y, r, h;
  // Nearest ray parameter t > 0 of o + t d on the side or the top cap, +inf when missed.
  double intersect(const Vector3d& o, const Vector3d& d) const {
    double best = std::numeric_limits<double>::infinity();
    const double ox = o.x() - x, oy = o.y() - y;
    const double a = d.x() * d.x() + d.y() * d.y(), b = ox * d.x() + oy * d.y(),
                 c = ox * ox + oy * oy - r * r;
    const double disc = b * b - a * c;
    if (a > 1e-12 && disc >= 0.0) {
      const double t = (-b - std::sqrt(disc)) / a;
      const double z = o.z() + t * d.z();
      if (t > 1e-9 && z >= 0.0 && z <= h) best = t;
    }
    if (std::abs(d.z()) > 1e-12) {
      const double t = (h - o.z()) / d.z();
      const double px = ox + t * d.x(), py = oy + t * d.y();
      if (t > 1e-9 && px * px + py * py <= r * r) best = std::min(best, t);
    }
    return best;
  }
};

struct BoxScene {
  std::vector<Aabb> boxes;
  std::vector<Cylinder> cylinders = {};  // default: keeps BoxScene{{boxes}} warning-free

  // Exact depth along the optical axis: the nearest hit of the pixel's ray (through the integer
  // pixel coordinates) with a box or the table; 0 (no return) where nothing is hit.
  DepthImage render(const PinholeIntrinsics& K, const Pose& T_world_camera) const {
    DepthImage depth(K.width, K.height, 0.0f);
    const Eigen::Matrix3d R = T_world_camera.linear();
    const Vector3d o = T_world_camera.translation();
    for (int v = 0; v < K.height; ++v)
      for (int u = 0; u < K.width; ++u) {
        const Vector3d d = R * K.ray(u, v);  // camera z component 1: the ray parameter is the depth
        double best = std::numeric_limits<double>::infinity();
        if (d.z() < -1e-12 && o.z() > 0.0) best = -o.z() / d.z();
        for (const Aabb& b : boxes) {
          double t0, t1;
          if (b.intersect_ray(o, d, &t0, &t1) && t0 > 1e-9 && t0 < best) best = t0;
        }
        for (const Cylinder& cyl : cylinders) best = std::min(best, cyl.intersect(o, d));
        if (std::isfinite(best)) depth.at(u, v) = static_cast<float>(best);
      }
    return depth;
  }
};

Aabb box_on_table(double x, double y, const Vector3d& size) {
  return Aabb(Vector3d(x - 0.5 * size.x(), y - 0.5 * size.y(), 0.0),
              Vector3d(x + 0.5 * size.x(), y + 0.5 * size.y(), size.z()));
}

const Config& config() {
  static const Config c;
  return c;
}

Pose view(double azimuth_deg, double elevation_deg) {
  return hemisphere_view(config().workspace.center(), 0.45, deg_to_rad(azimuth_deg),
                         deg_to_rad(elevation_deg));
}

// "Seen from above": the top view plus four views at 60 deg elevation around the scene.
std::vector<Pose> top_views() {
  return {view(0, 90), view(30, 60), view(120, 60), view(210, 60), view(300, 60)};
}

perception::TsdfVolume integrate(const BoxScene& scene, const std::vector<Pose>& views) {
  perception::TsdfVolume tsdf(config());
  const PinholeIntrinsics& K = config().camera.intrinsics;
  for (const Pose& T : views) tsdf.integrate(scene.render(K, T), K, T, config().tsdf.max_depth);
  return tsdf;
}

double voxel() { return config().grid().voxel_size(); }

bool is_top_down(const Grasp& g, double max_angle_deg = 15.0) {
  return g.approach().dot(Vector3d(0, 0, -1)) > std::cos(deg_to_rad(max_angle_deg));
}

Pose top_down_pose(const Vector3d& position, const Vector3d& closing) {
  return grasp_pose(position, Vector3d(0, 0, -1), closing);
}

// Scene maps are built once per test binary (rendering dominates the cost).
const perception::TsdfVolume& cube_map() {
  static const perception::TsdfVolume tsdf =
      integrate(BoxScene{{box_on_table(0.5, 0.0, Vector3d(0.05, 0.05, 0.05))}}, top_views());
  return tsdf;
}

// ---------------------------------------------------------------------------------------------------
// Grasp frame and hand model.

TEST(GraspFrame, GraspPoseHasApproachAsZAndClosingAsY) {
  const Pose p = grasp_pose(Vector3d(1, 2, 3), Vector3d(0, 0, -2), Vector3d(1, 0, 0.5));
  EXPECT_TRUE(is_valid_pose(p, 1e-12));
  EXPECT_TRUE(p.linear().col(2).isApprox(Vector3d(0, 0, -1)));
  EXPECT_TRUE(
      p.linear().col(1).isApprox(Vector3d(1, 0, 0)));  // orthogonalised against the approach
  EXPECT_NEAR(p.linear().determinant(), 1.0, 1e-12);
  Grasp g{p, 0.05, 0.9};
  EXPECT_TRUE(g.position().isApprox(Vector3d(1, 2, 3)));
  EXPECT_TRUE(g.approach().isApprox(Vector3d(0, 0, -1)));
}

TEST(GraspFrame, ContactsLieHalfTheWidthEitherSideAlongTheClosingAxis) {
  const Grasp g{grasp_pose(Vector3d(1, 2, 3), Vector3d(0, 0, -1), Vector3d(0, 1, 0)), 0.06, 0.9};
  const auto c = g.contacts();
  EXPECT_TRUE(c[0].isApprox(Vector3d(1, 1.97, 3)));
  EXPECT_TRUE(c[1].isApprox(Vector3d(1, 2.03, 3)));
}

TEST(GraspFrame, SortByQualityIsStableAndDescending) {
  std::vector<Grasp> g(4);
  g[0].quality = 0.5;
  g[1].quality = 0.9;
  g[2].quality = 0.5;
  g[3].quality = 0.7;
  g[0].width = 1;
  g[2].width = 2;
  sort_by_quality(&g);
  EXPECT_DOUBLE_EQ(g[0].quality, 0.9);
  EXPECT_DOUBLE_EQ(g[1].quality, 0.7);
  EXPECT_DOUBLE_EQ(g[2].width, 1);  // equal qualities keep their order
  EXPECT_DOUBLE_EQ(g[3].width, 2);
}

TEST(HandModel, FingersOpenSymmetricallyAlongY) {
  const HandModel hand;
  const Aabb left = hand.finger(0.06, -1), right = hand.finger(0.06, +1);
  EXPECT_DOUBLE_EQ(left.max.y(), -0.03);
  EXPECT_DOUBLE_EQ(right.min.y(), 0.03);
  EXPECT_NEAR(right.max.y() - right.min.y(), 0.0152, 1e-12);
  // Pads span hand z 0.0944..0.1129 (TCP at 0.1034): the pad centre is at the TCP.
  EXPECT_NEAR(hand.pad_center_z - hand.pad_half_z, 0.0944 - 0.1034, 1e-4);
  EXPECT_NEAR(hand.finger_tip_z, 0.1129 - 0.1034, 1e-9);
  // The palm is long along the closing axis and sits behind the finger bases.
  EXPECT_GT(hand.palm.extents().y(), hand.palm.extents().x());
  EXPECT_DOUBLE_EQ(hand.palm.max.z(), hand.finger_base_z);
  EXPECT_EQ(hand.parts(0.08).size(), 4u);
}

// ---------------------------------------------------------------------------------------------------
// Registry.

TEST(GraspRegistry, BuiltinAntipodalIsRegisteredAndCreated) {
  register_builtin_grasp_detectors();
  register_builtin_grasp_detectors();  // idempotent
  const auto names = grasp_detector_names();
  EXPECT_NE(std::find(names.begin(), names.end(), "antipodal"), names.end());
  auto det = make_grasp_detector("antipodal", config().grasp);
  ASSERT_NE(det, nullptr);
  EXPECT_EQ(det->name(), "antipodal");
}

TEST(GraspRegistry, UnknownNameThrowsNotFoundListingNames) {
  register_builtin_grasp_detectors();
  try {
    make_grasp_detector("vgn-net", config().grasp);
    FAIL() << "expected NotFoundError";
  } catch (const NotFoundError& e) {
    EXPECT_NE(std::string(e.what()).find("vgn-net"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("antipodal"), std::string::npos);
  }
}

TEST(GraspRegistry, CustomDetectorPlugsIn) {
  class Fixed : public GraspDetector {
   public:
    std::vector<Grasp> detect(const perception::TsdfVolume&) override {
      return {Grasp{Pose::Identity(), 0.04, 0.8}};
    }
    std::string name() const override { return "fixed"; }
  };
  register_grasp_detector("test-fixed",
                          [](const GraspConfig&) { return std::make_unique<Fixed>(); });
  auto det = make_grasp_detector("test-fixed", config().grasp);
  const auto grasps = det->detect(cube_map());
  ASSERT_EQ(grasps.size(), 1u);
  EXPECT_DOUBLE_EQ(grasps[0].width, 0.04);
  EXPECT_THROW(
      register_grasp_detector("", [](const GraspConfig&) { return std::make_unique<Fixed>(); }),
      InputError);
  EXPECT_THROW(register_grasp_detector("x", nullptr), InputError);
}

TEST(GraspRegistry, FactoryUsesConfiguredFrictionAndRejectsNonPositive) {
  GraspConfig cfg;
  cfg.friction_coefficient = 0.3;
  AntipodalDetector det(cfg);
  EXPECT_DOUBLE_EQ(det.options().friction_coefficient, 0.3);
  cfg.friction_coefficient = 0.0;
  EXPECT_THROW(AntipodalDetector{cfg}, ConfigError);
  AntipodalOptions bad;
  bad.weight_width = 0.5;  // weights no longer sum to 1
  EXPECT_THROW(AntipodalDetector{bad}, ConfigError);
}

// ---------------------------------------------------------------------------------------------------
// Detector on analytic maps.

TEST(AntipodalDetector, EmptyAndTableOnlyMapsGiveNoGrasps) {
  AntipodalDetector det;
  perception::TsdfVolume empty(config());
  EXPECT_TRUE(det.detect(empty).empty());
  const auto table_only = integrate(BoxScene{}, top_views());
  EXPECT_TRUE(det.detect(table_only).empty());
}

class CubePlacement : public ::testing::TestWithParam<Vector3d> {};

// A 5 cm cube alone on the table, seen from above: a top-down grasp across a 5 cm side near the box
// centre, width within 5 mm of 5 cm, q > 0.7. Placements: the workspace centre (faces 1.25 mm from
// voxel centres, the hardest case for the 7.5 mm grid) and an arbitrary offset.
TEST_P(CubePlacement, TopDownGraspAcrossTheCubeNearItsCentre) {
  const Vector3d xy = GetParam();
  const Aabb cube = box_on_table(xy.x(), xy.y(), Vector3d(0.05, 0.05, 0.05));
  const auto tsdf = integrate(BoxScene{{cube}}, top_views());
  AntipodalDetector det;
  const auto grasps = det.detect(tsdf);
  ASSERT_FALSE(grasps.empty());
  bool found = false;
  for (const Grasp& g : grasps) {
    const Vector3d p = g.position();
    const bool across_side = std::abs(g.closing().x()) > std::cos(deg_to_rad(15)) ||
                             std::abs(g.closing().y()) > std::cos(deg_to_rad(15));
    if (is_top_down(g) && across_side && (p.head<2>() - xy.head<2>()).norm() < 2 * voxel() &&
        p.z() > 0.0 && p.z() < 0.05 && std::abs(g.width - 0.05) < 0.005 && g.quality > 0.7)
      found = true;
  }
  EXPECT_TRUE(found) << "best: q " << grasps[0].quality << " w " << grasps[0].width << " at "
                     << grasps[0].position().transpose();
}

INSTANTIATE_TEST_SUITE_P(Placements, CubePlacement,
                         ::testing::Values(Vector3d(0.5, 0.0, 0.0), Vector3d(0.4625, 0.0335, 0.0)));

TEST(AntipodalDetector, OutputIsSortedValidAndSuppressed) {
  AntipodalDetector det;
  const auto grasps = det.detect(cube_map());
  ASSERT_GE(grasps.size(), 2u);
  const HandModel hand;
  for (std::size_t i = 0; i < grasps.size(); ++i) {
    const Grasp& g = grasps[i];
    EXPECT_TRUE(is_valid_pose(g.pose, 1e-9));
    EXPECT_GT(g.quality, 0.0);
    EXPECT_LE(g.quality, 1.0);
    EXPECT_GT(g.width, det.options().min_width);
    EXPECT_LT(g.width, hand.max_width - det.options().width_margin);
    if (i > 0) {
      EXPECT_GE(grasps[i - 1].quality, g.quality);
    }
    for (std::size_t j = 0; j < i; ++j)  // non-maximum suppression within 2 voxels
      EXPECT_GT((grasps[j].position() - g.position()).norm(), 2 * voxel());
  }
  EXPECT_EQ(det.last_stats().accepted, grasps.size());
  EXPECT_GT(det.last_stats().candidates, det.last_stats().scored);
}

TEST(LearnedDetector, ShippedModelGivesSortedProbabilitiesOnTheCube) {
  register_builtin_grasp_detectors();
  GraspConfig config;
  config.detector = "learned";
  auto det = make_grasp_detector("learned", config);
  const auto grasps = det->detect(cube_map());
  ASSERT_GE(grasps.size(), 2u);
  for (std::size_t i = 0; i < grasps.size(); ++i) {
    EXPECT_TRUE(is_valid_pose(grasps[i].pose, 1e-9));
    EXPECT_GE(grasps[i].quality, 0.0);
    EXPECT_LE(grasps[i].quality, 1.0);
    if (i > 0) {
      EXPECT_GE(grasps[i - 1].quality, grasps[i].quality);
    }
  }
  // A cube alone on the table: the best grasp is one the model is confident about.
  EXPECT_GT(grasps.front().quality, 0.7);
}

// The learned detector's hand-part state counts form c + R * o from per-axis products instead of
// the 3x3 product per lattice point, which is exact only as long as Eigen keeps summing the
// products in this order (rows 0 and 1 as one SSE2 packet, row 2 by its pairwise redux). The
// features must not change by a bit (the shipped model was trained on them): pin the order.
TEST(LearnedDetector, LatticePointSumsMatchEigensProduct) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int mismatches = 0;
  for (int t = 0; t < 20000; ++t) {
    const Vector3d a = Vector3d(u(rng), u(rng), u(rng)).normalized();
    const Pose pose =
        grasp_pose(Vector3d(u(rng), u(rng), u(rng)), a, Vector3d(u(rng), u(rng), 1.0));
    const Eigen::Matrix3d R = pose.linear();
    const Vector3d c = pose.translation();
    const Vector3d o(0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng));
    const Vector3d p = c + R * o;
    const double x = o.x(), y = o.y(), z = o.z();
    const double px = c.x() + ((R(0, 0) * x + R(0, 1) * y) + R(0, 2) * z);
    const double py = c.y() + ((R(1, 0) * x + R(1, 1) * y) + R(1, 2) * z);
    const double pz = c.z() + (R(2, 0) * x + (R(2, 1) * y + R(2, 2) * z));
    if (px != p.x() || py != p.y() || pz != p.z()) ++mismatches;
  }
  EXPECT_EQ(mismatches, 0);
}

// Brute-force reference of the learned detector's hand-part features and its descent check:
// every lattice point transformed and looked up on its own, from the TSDF's own arrays.
class HandPartReference {
 public:
  HandPartReference(const perception::TsdfVolume& tsdf, const LearnedDetectorOptions& o)
      : tsdf_(tsdf), o_(o), spacing_(o.feature_spacing_voxels * tsdf.grid().voxel_size()) {}

  struct Counts {
    int total = 0, unknown = 0, occupied = 0;
  };

  // MapField's voxel state of p: 0 free, 1 occupied, 2 unknown (free outside the grid).
  int state(const Vector3d& p) const {
    const GridSpec& g = tsdf_.grid();
    const int n = g.resolution();
    const double h = g.voxel_size();
    const Vector3d q = (p - g.origin()) / h;
    for (int a = 0; a < 3; ++a)
      if (!(q[a] >= 0 && q[a] < n)) return 0;
    const int i = static_cast<int>(q.x()), j = static_cast<int>(q.y()), k = static_cast<int>(q.z());
    const std::size_t idx = (static_cast<std::size_t>(i) * n + j) * n + k;
    if (g.origin().z() + (k + 0.5) * h < o_.sampler.table_height) return 1;
    if (!(tsdf_.weights()[idx] > 0.0f)) return 2;
    return tsdf_.values()[idx] > 0.0f ? 0 : 1;
  }

  std::vector<Vector3d> lattice(const Aabb& box) const {
    std::vector<Vector3d> pts;
    int n[3];
    const Vector3d ext = box.extents();
    for (int a = 0; a < 3; ++a)
      n[a] = std::max(2, static_cast<int>(std::ceil(ext[a] / spacing_ - 1e-9)) + 1);
    const Vector3d d(ext.x() / (n[0] - 1), ext.y() / (n[1] - 1), ext.z() / (n[2] - 1));
    for (int k = 0; k < n[2]; ++k)
      for (int i = 0; i < n[0]; ++i)
        for (int j = 0; j < n[1]; ++j)
          pts.emplace_back(box.min.x() + d.x() * i, box.min.y() + d.y() * j,
                           box.min.z() + d.z() * k);
    return pts;
  }

  Counts count(const std::vector<Aabb>& boxes, const Pose& pose) const {
    Counts c;
    for (const Aabb& box : boxes)
      for (const Vector3d& o : lattice(box)) {
        const int s = state(pose.translation() + pose.linear() * o);
        ++c.total;
        c.unknown += s == 2;
        c.occupied += s == 1;
      }
    return c;
  }

  // Features 17-22: palm, camera, approach fingers (unknown, occupied), finger sweep (unknown,
  // occupied).
  std::array<float, 6> features(const Grasp& g) const {
    const AntipodalOptions& s = o_.sampler;
    const HandModel& hand = s.hand;
    const double W = hand.max_width;
    Aabb palm = hand.palm, cam = hand.camera;
    palm.min.z() -= s.approach_sweep;
    cam.min.z() -= s.approach_sweep;
    std::vector<Aabb> fingers, sweep;
    for (int side = -1; side <= 1; side += 2) {
      Aabb f = hand.finger(W, side);
      f.max.z() = f.min.z();
      f.min.z() -= s.approach_sweep;
      fingers.push_back(f);
      const double inner = 0.5 * g.width + s.contact_tolerance;
      const double outer = 0.5 * W + hand.finger_thickness;
      if (outer <= inner) continue;
      sweep.emplace_back(
          Vector3d(-hand.finger_half_x, side < 0 ? -outer : inner, hand.finger_base_z),
          Vector3d(hand.finger_half_x, side < 0 ? -inner : outer, hand.finger_tip_z));
    }
    const Counts p = count({palm}, g.pose);
    const Counts c = hand.include_camera ? count({cam}, g.pose) : Counts();
    const Counts f = count(fingers, g.pose);
    const Counts w = count(sweep, g.pose);
    auto frac = [](int num, int den) {
      return static_cast<float>(den > 0 ? static_cast<double>(num) / den : 0.0);
    };
    return {frac(p.unknown, p.total),  frac(c.unknown, c.total), frac(f.unknown, f.total),
            frac(f.occupied, f.total), frac(w.unknown, w.total), frac(w.occupied, w.total)};
  }

  bool descent_clear(const Grasp& g) const {
    const AntipodalOptions& s = o_.sampler;
    const Vector3d m = Vector3d::Constant(o_.approach_margin);
    const Vector3d c = g.pose.translation();
    const double top = s.table_height + o_.descent_height;
    const double h = tsdf_.grid().voxel_size();
    for (const Aabb& part : s.hand.parts(s.hand.max_width)) {
      Aabb box(part.min - m, part.max + m);
      box.max.z() = part.max.z();
      box.min.z() -= s.approach_sweep;
      box.max.z() -= s.approach_sweep;
      for (const Vector3d& o : lattice(box))
        for (double dz = 0.0;; dz += h) {
          const Vector3d p = c + Vector3d(0, 0, dz) + g.pose.linear() * o;
          if (p.z() >= s.table_height && state(p) == 1) return false;
          if (c.z() + dz - s.approach_sweep >= top) break;
        }
    }
    return true;
  }

 private:
  const perception::TsdfVolume& tsdf_;
  const LearnedDetectorOptions& o_;
  double spacing_;
};

TEST(LearnedDetector, HandPartFeaturesAndDescentMatchABruteForceReference) {
  // The cube seen from above, and the YCB scene data/scenes/occluded_soup_can.json from three
  // views (bm_grasp's map: much of it unknown, clutter that fails descents).
  const ObjectCatalog catalog =
      ObjectCatalog::load(std::string(NBVGRASP_TEST_DATA_DIR) + "/objects/catalog.json");
  const sim::Scene scene = sim::load_scene(
      std::string(NBVGRASP_TEST_DATA_DIR) + "/scenes/occluded_soup_can.json", catalog);
  const sim::RgbdRenderer renderer(scene, catalog);
  perception::TsdfVolume ycb_map(config());
  const auto& cam = config().camera;
  for (const auto& [az, el] : {std::pair{180.0, 40.0}, {120.0, 60.0}, {240.0, 60.0}}) {
    const Pose T = view(az, el);
    const sim::RgbdFrame f =
        renderer.render(T, cam.intrinsics, cam.near, cam.far, sim::RenderChannels::kDepthInstance);
    ycb_map.integrate(f.depth, f.intrinsics, T, config().tsdf.max_depth);
  }
  int descent_failures = 0;
  const perception::TsdfVolume* maps[] = {&cube_map(), &ycb_map};
  for (const perception::TsdfVolume* map : maps) {
    for (double spacing : {2.0, 1.5}) {
      LearnedDetectorOptions o;
      o.feature_spacing_voxels = spacing;
      LearnedDetector det(o);
      const HandPartReference ref(*map, o);
      const auto candidates = det.candidates(*map, false);
      ASSERT_GT(candidates.size(), 50u);
      int mismatches = 0, descent_checked = 0;
      for (std::size_t i = 0; i < candidates.size(); ++i) {
        const GraspCandidate& c = candidates[i];
        const std::array<float, 6> want = ref.features(c.grasp);
        for (int f = 0; f < 6; ++f)
          if (c.features[17 + f] != want[f]) ++mismatches;
        if (i % 16 != 0) continue;  // the descent check on a sample (each builds its own field)
        CertainRejection r = CertainRejection::kNone;
        const GraspCandidate again = evaluate_learned_candidate(*map, c.grasp.pose, o, &r);
        if (r != CertainRejection::kNone && r != CertainRejection::kDescent) continue;
        ++descent_checked;
        if ((r == CertainRejection::kNone) != ref.descent_clear(again.grasp)) ++mismatches;
        if (r == CertainRejection::kDescent) ++descent_failures;
      }
      EXPECT_EQ(mismatches, 0) << "spacing " << spacing;
      EXPECT_GT(descent_checked, 5);
    }
  }
  EXPECT_GT(descent_failures, 5);
}

TEST(LearnedDetector, WithoutAModelDetectThrowsAndCandidatesWork) {
  LearnedDetector det;
  EXPECT_THROW(det.detect(cube_map()), InputError);
  const auto candidates = det.candidates(cube_map());
  ASSERT_FALSE(candidates.empty());
  for (const GraspCandidate& c : candidates)
    for (float f : c.features) EXPECT_TRUE(std::isfinite(f));
}

// The hand is symmetric under a half turn about the approach but for the camera on its +x face,
// and grasps are executed as posed. A tall box 2 cm beside the cube leaves room for the palm of
// the top grasps that close across the cube along y, but not for the camera on the box's side:
// such grasps are kept with the camera turned to the free side (none put it into the box),
// nearly as many as on the cube alone, where either side is free.
TEST(LearnedDetector, CandidatesTurnTheCameraAwayFromATallNeighbour) {
  const Aabb cube = box_on_table(0.5, 0.0, Vector3d(0.05, 0.05, 0.05));
  const Aabb tall = box_on_table(0.565, 0.0, Vector3d(0.04, 0.08, 0.15));
  const HandModel hand;
  LearnedDetector det;
  const auto top_grasps_across_y = [&](const perception::TsdfVolume& tsdf) {
    std::vector<Grasp> out;
    for (const GraspCandidate& c : det.candidates(tsdf)) {
      const Vector3d p = c.grasp.position();
      if (std::abs(p.x() - 0.5) < 0.025 && std::abs(p.y()) < 0.025 && is_top_down(c.grasp, 10.0) &&
          std::abs(c.grasp.closing().y()) > 0.98)
        out.push_back(c.grasp);
    }
    return out;
  };
  const auto alone = top_grasps_across_y(cube_map());
  const auto beside = top_grasps_across_y(integrate(BoxScene{{cube, tall}}, top_views()));
  for (const Grasp& g : beside)
    for (int k = 0; k < 8; ++k) {
      const Vector3d corner((k & 1) ? hand.camera.max.x() : hand.camera.min.x(),
                            (k & 2) ? hand.camera.max.y() : hand.camera.min.y(),
                            (k & 4) ? hand.camera.max.z() : hand.camera.min.z());
      EXPECT_FALSE(tall.contains(g.pose * corner))
          << "camera corner in the box, grasp at " << g.position().transpose();
    }
  ASSERT_GT(alone.size(), 4u);
  // Measured 26 of 32; 18 when the camera side is not chosen.
  EXPECT_GE(beside.size() * 10, alone.size() * 7);
}

float learned_feature(const GraspCandidate& c, const std::string& name) {
  const auto& names = grasp_feature_names();
  const auto it = std::find(names.begin(), names.end(), name);
  EXPECT_NE(it, names.end()) << name;
  return c.features[static_cast<std::size_t>(it - names.begin())];
}

// The body gap: a top grasp of a 5 cm cube with its TCP at 3 cm has the palm's face at 6.74 cm
// (TCP + 3.74 cm), about 2 cm above the cube's top voxels; a neighbour under the palm's end whose
// top is at 6.2 cm leaves about half a centimetre and lies in the 1 cm shell around the palm's
// sweep, where the cube alone puts nothing. A tall neighbour just beyond the palm's end is in the
// shell too and does not change the gap.
TEST(LearnedDetector, BodyGapAndShellSeeNeighboursNearThePalm) {
  const Aabb cube = box_on_table(0.5, 0.0, Vector3d(0.05, 0.05, 0.05));
  const Aabb low = box_on_table(0.5, 0.075, Vector3d(0.04, 0.03, 0.062));
  const Aabb tall = box_on_table(0.5, 0.125, Vector3d(0.04, 0.04, 0.15));
  LearnedDetectorOptions o;
  o.check_descent = false;
  const Pose pose = top_down_pose(Vector3d(0.5, 0.0, 0.03), Vector3d::UnitY());
  const auto candidate = [&](const std::vector<Aabb>& boxes) {
    CertainRejection r = CertainRejection::kNone;
    const GraspCandidate c =
        evaluate_learned_candidate(integrate(BoxScene{boxes}, top_views()), pose, o, &r);
    EXPECT_EQ(r, CertainRejection::kNone);
    return c;
  };
  const GraspCandidate alone = candidate({cube});
  const GraspCandidate beside_low = candidate({cube, low});
  const GraspCandidate beside_tall = candidate({cube, tall});
  const double face = 0.03 + 0.0374;
  EXPECT_NEAR(learned_feature(alone, "palm_gap_occupied"), face - 0.05, 1.5 * voxel());
  EXPECT_NEAR(learned_feature(beside_low, "palm_gap_occupied"), face - 0.062, voxel());
  EXPECT_LT(learned_feature(beside_low, "palm_gap_occupied"),
            learned_feature(alone, "palm_gap_occupied") - voxel());
  EXPECT_LE(learned_feature(alone, "palm_gap_nonfree"),
            learned_feature(alone, "palm_gap_occupied"));
  EXPECT_EQ(learned_feature(alone, "body_shell_occupied"), 0.0f);
  EXPECT_GT(learned_feature(beside_low, "body_shell_occupied"), 0.0f);
  EXPECT_GT(learned_feature(beside_tall, "body_shell_occupied"), 0.0f);
  EXPECT_EQ(learned_feature(beside_tall, "palm_gap_occupied"),
            learned_feature(alone, "palm_gap_occupied"));
}

// The finger gaps: a top grasp across a box's width w opens the fingers to 8 cm, so their inner
// faces stand (8 cm - w) / 2 from its sides; a wider box leaves less, a box narrower than 4 cm
// leaves more than the 2 cm the gap is looked for.
TEST(LearnedDetector, FingerGapIsTheOpenFingersClearanceFromTheBoxSides) {
  LearnedDetectorOptions o;
  o.check_descent = false;
  const auto gap = [&](double w) {
    CertainRejection r = CertainRejection::kNone;
    const GraspCandidate c = evaluate_learned_candidate(
        integrate(BoxScene{{box_on_table(0.5, 0.0, Vector3d(0.05, w, 0.05))}}, top_views()),
        top_down_pose(Vector3d(0.5, 0.0, 0.03), Vector3d::UnitY()), o, &r);
    EXPECT_EQ(r, CertainRejection::kNone) << w;
    return learned_feature(c, "finger_gap_occupied");
  };
  EXPECT_NEAR(gap(0.05), 0.015, voxel());
  EXPECT_NEAR(gap(0.06), 0.010, voxel());
  EXPECT_LT(gap(0.06), gap(0.05));
  EXPECT_EQ(gap(0.03), 0.02f);
}

// The learned detector computes only the feature groups its model reads: a model of the first 28
// features scores each detected grasp as it scores that candidate with every feature computed.
TEST(LearnedDetector, SkippedFeatureGroupsDoNotChangeTheModelsScores) {
  const auto model = std::make_shared<const GraspQualityModel>(
      GraspQualityModel::load(default_data_dir() + "/models/grasp_quality_ode_uniform.json"));
  LearnedDetectorOptions o;
  LearnedDetector det(o, model);
  const std::vector<GraspCandidate> all = det.candidates(cube_map(), false);
  const std::vector<double> q = predict_candidate_quality(*model, all);
  const std::vector<Grasp> detected = det.detect(cube_map());
  ASSERT_FALSE(detected.empty());
  for (const Grasp& g : detected) {
    const auto it = std::find_if(all.begin(), all.end(), [&](const GraspCandidate& c) {
      return c.grasp.pose.matrix() == g.pose.matrix() && c.grasp.width == g.width;
    });
    ASSERT_NE(it, all.end());
    EXPECT_EQ(g.quality, q[static_cast<std::size_t>(it - all.begin())]);
  }
}

// The mass features: a 20 cm bar grasped across its middle has the material's centroid on the
// closing line (no lever arm for gravity); grasped 7 cm from its middle, the centroid of the bar
// within 10 cm lies about 3.5 cm inward, horizontally, and more material is near the middle.
TEST(LearnedDetector, MassFeaturesGiveTheLeverArmOfABarGraspedOffCentre) {
  const perception::TsdfVolume bar =
      integrate(BoxScene{{box_on_table(0.5, 0.0, Vector3d(0.2, 0.04, 0.04))}}, top_views());
  const auto& feature = learned_feature;
  LearnedDetectorOptions o;
  o.check_descent = false;
  CertainRejection r_mid = CertainRejection::kNone, r_end = CertainRejection::kNone;
  const GraspCandidate mid = evaluate_learned_candidate(
      bar, top_down_pose(Vector3d(0.5, 0.0, 0.02), Vector3d::UnitY()), o, &r_mid);
  const GraspCandidate end = evaluate_learned_candidate(
      bar, top_down_pose(Vector3d(0.57, 0.0, 0.02), Vector3d::UnitY()), o, &r_end);
  ASSERT_EQ(r_mid, CertainRejection::kNone);
  ASSERT_EQ(r_end, CertainRejection::kNone);
  EXPECT_LT(feature(mid, "arm_10cm"), 0.5 * voxel());
  EXPECT_LT(feature(mid, "arm_5cm"), 0.5 * voxel());
  EXPECT_GT(feature(end, "arm_10cm"), 0.025);
  EXPECT_LT(feature(end, "arm_10cm"), 0.045);
  EXPECT_GT(feature(end, "arm_5cm"), 0.005);
  EXPECT_GT(feature(mid, "mass_10cm"), feature(end, "mass_10cm"));
  // At least the bar's 4 x 4 x 20 cm (0.32 l) within 10 cm of its middle, the hidden space below
  // its top face included.
  EXPECT_GT(feature(mid, "mass_10cm"), 0.3);
  for (const GraspCandidate* c : {&mid, &end})
    for (float f : c->features) EXPECT_TRUE(std::isfinite(f));
}

// A model of an older build names fewer features than this build computes: it keeps working on
// its own features (the previous model file, data/models/grasp_quality_ode_uniform.json, was
// trained on the first 28).
TEST(LearnedDetector, ModelOnASubsetOfTheFeaturesScoresTheirColumns) {
  const auto model = std::make_shared<const GraspQualityModel>(
      GraspQualityModel::load(default_data_dir() + "/models/grasp_quality_ode_uniform.json"));
  ASSERT_LT(model->feature_names().size(), grasp_feature_names().size());
  LearnedDetector det(LearnedDetectorOptions{}, model);
  const std::vector<GraspCandidate> candidates = det.candidates(cube_map(), false);
  ASSERT_FALSE(candidates.empty());
  const std::vector<double> q = predict_candidate_quality(*model, candidates);
  const std::vector<std::size_t> columns =
      model_feature_columns(*model, grasp_feature_names(), "test");
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    std::vector<float> row;
    for (std::size_t k : columns) row.push_back(candidates[i].features[k]);
    EXPECT_EQ(q[i], std::clamp(model->predict(row), 0.0, 1.0));
  }
  // A build whose features end before the analytic factors (index 23) lacks some of the model's.
  std::vector<std::string> fewer(grasp_feature_names().begin(), grasp_feature_names().begin() + 23);
  try {
    model_feature_columns(*model, fewer, "old.json");
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("old.json"), std::string::npos) << what;
    EXPECT_NE(what.find("'analytic_antipodal'"), std::string::npos) << what;
  }
}

// The cube's top faces straight up: with tilted approaches on, candidates come in at 30 deg from
// vertical from each of the four azimuths (x, y, -x, -y); without, none does.
TEST(LearnedDetector, TiltedApproachesComeInAtTheirAngleFromEachAzimuth) {
  const auto tilted_at = [](const std::vector<GraspCandidate>& cands, int k) {
    const double phi = M_PI / 2 * k, t = deg_to_rad(30.0);
    const Vector3d a(std::sin(t) * std::cos(phi), std::sin(t) * std::sin(phi), -std::cos(t));
    std::size_t n = 0;
    for (const GraspCandidate& c : cands)
      n += c.grasp.approach().dot(a) > std::cos(deg_to_rad(1.0));
    return n;
  };
  LearnedDetectorOptions on;
  LearnedDetectorOptions off;
  off.tilted_approaches = 0;
  const auto with = LearnedDetector(on).candidates(cube_map(), false);
  const auto without = LearnedDetector(off).candidates(cube_map(), false);
  for (int k = 0; k < 4; ++k) {
    EXPECT_GT(tilted_at(with, k), 0u) << k;
    EXPECT_EQ(tilted_at(without, k), 0u) << k;
  }
  EXPECT_GT(with.size(), without.size());
  off.tilted_approaches = -1;
  EXPECT_THROW(LearnedDetector{off}, ConfigError);
}

// Two cubes 14 cm apart: nothing links their grasps (no candidate lies between them), so the
// grasps detect_in finds in one cube's box are exactly the full detection's there, and the other
// cube's candidates are never evaluated.
const perception::TsdfVolume& two_cubes_map() {
  static const perception::TsdfVolume tsdf =
      integrate(BoxScene{{box_on_table(0.5, -0.07, Vector3d(0.05, 0.05, 0.05)),
                          box_on_table(0.5, 0.07, Vector3d(0.05, 0.05, 0.05))}},
                top_views());
  return tsdf;
}

std::size_t rejection_total(const GraspDetector& det) {
  std::size_t n = 0;
  for (const auto& [reason, count] : det.diagnostics()) n += count;
  return n;
}

TEST(LearnedDetector, DetectInFindsTheRegionsGraspsOfTheWholeMapAndEvaluatesLess) {
  register_builtin_grasp_detectors();
  auto det = make_grasp_detector("learned", GraspConfig());
  const std::vector<Grasp> all = det->detect(two_cubes_map());
  const std::size_t all_rejected = rejection_total(*det);
  const Aabb region(Vector3d(0.475, -0.095, 0.0), Vector3d(0.525, -0.045, 0.05));
  const std::vector<Grasp> near = det->detect_in(two_cubes_map(), region);
  std::vector<Grasp> expected;
  for (const Grasp& g : all)
    if (region.contains(g.position())) expected.push_back(g);
  ASSERT_GE(expected.size(), 2u);
  ASSERT_EQ(near.size(), expected.size());
  for (std::size_t i = 0; i < near.size(); ++i) {
    EXPECT_EQ(near[i].quality, expected[i].quality) << i;
    EXPECT_TRUE(near[i].pose.isApprox(expected[i].pose, 0.0)) << i;
  }
  // Candidates of the other cube were skipped: fewer were rejected.
  EXPECT_LT(rejection_total(*det) * 10, all_rejected * 7);
}

TEST(LearnedDetector, DetectInAnEmptyRegionFindsNothingAndClearsTheDiagnostics) {
  register_builtin_grasp_detectors();
  auto det = make_grasp_detector("learned", GraspConfig());
  ASSERT_FALSE(det->detect(cube_map()).empty());
  ASSERT_GT(rejection_total(*det), 0u);
  EXPECT_TRUE(det->detect_in(cube_map(), Aabb()).empty());
  EXPECT_TRUE(det->diagnostics().empty());
}

TEST(GraspDetector, DefaultDetectInKeepsTheWholeMapsGraspsInTheRegion) {
  AntipodalDetector det{GraspConfig()};
  const std::vector<Grasp> all = det.detect(two_cubes_map());
  const Aabb region(Vector3d(0.475, 0.045, 0.0), Vector3d(0.525, 0.095, 0.05));
  const std::vector<Grasp> near = det.detect_in(two_cubes_map(), region);
  std::size_t in_region = 0;
  for (const Grasp& g : all) in_region += region.contains(g.position());
  ASSERT_GT(in_region, 0u);
  EXPECT_EQ(near.size(), in_region);
  for (const Grasp& g : near) EXPECT_TRUE(region.contains(g.position()));
  EXPECT_LT(near.size(), all.size());
}

TEST(LearnedDetector, MissingModelFileIsNamed) {
  register_builtin_grasp_detectors();
  GraspConfig config;
  config.quality_model = "/nonexistent/model.json";
  try {
    make_grasp_detector("learned", config);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/model.json"), std::string::npos) << e.what();
  }
}

TEST(AntipodalDetector, DetectionIsDeterministic) {
  AntipodalDetector a, b;
  const auto g1 = a.detect(cube_map());
  const auto g2 = b.detect(cube_map());
  const auto g3 = a.detect(cube_map());
  ASSERT_EQ(g1.size(), g2.size());
  ASSERT_EQ(g1.size(), g3.size());
  for (std::size_t i = 0; i < g1.size(); ++i) {
    EXPECT_TRUE(g1[i].pose.matrix() == g2[i].pose.matrix());
    EXPECT_EQ(g1[i].quality, g2[i].quality);
    EXPECT_EQ(g1[i].width, g3[i].width);
  }
}

TEST(AntipodalDetector, RegistryDetectorMatchesDirectInstance) {
  register_builtin_grasp_detectors();
  auto det = make_grasp_detector("antipodal", config().grasp);
  AntipodalDetector direct(config().grasp);
  const auto a = det->detect(cube_map());
  const auto b = direct.detect(cube_map());
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_EQ(a[i].quality, b[i].quality);
}

// A 5 x 10 cm box: every grasp closes across the 5 cm side (x), none across the 10 cm side.
TEST(AntipodalDetector, GraspsOnlyAcrossTheNarrowSideOfALongBox) {
  const auto tsdf =
      integrate(BoxScene{{box_on_table(0.5, 0.0, Vector3d(0.05, 0.10, 0.05))}}, top_views());
  AntipodalDetector det;
  const auto grasps = det.detect(tsdf);
  ASSERT_FALSE(grasps.empty());
  for (const Grasp& g : grasps) {
    EXPECT_GT(std::abs(g.closing().x()), std::cos(deg_to_rad(25)))
        << "closing " << g.closing().transpose();
    EXPECT_LT(g.width, 0.06);
  }
}

// A soup-can-sized cylinder: every grasp good enough for the filter closes through (near) the axis,
// where the contact normals are antipodal; a chord 1 cm off the axis already tilts them by 17 deg.
TEST(AntipodalDetector, GraspsOnACylinderCloseThroughItsAxis) {
  BoxScene scene;
  scene.cylinders.push_back({0.5, 0.0, 0.033, 0.10});
  const auto tsdf = integrate(scene, top_views());
  AntipodalDetector det;
  const auto grasps = det.detect(tsdf);
  int good = 0;
  for (const Grasp& g : grasps) {
    if (g.quality <= config().grasp.quality_threshold) continue;
    ++good;
    // Distance from the axis to the closing line, in the horizontal plane for horizontal closings.
    const Vector3d axis_point(0.5, 0.0, g.position().z());
    const Vector3d rel = axis_point - g.position();
    const double offset = (rel - rel.dot(g.closing()) * g.closing()).norm();
    EXPECT_LT(offset, 0.006) << "grasp at " << g.position().transpose() << " closing "
                             << g.closing().transpose() << " q " << g.quality;
    EXPECT_NEAR(g.width, 0.066, 2 * voxel());
  }
  EXPECT_GT(good, 0);
}

// The YCB scene data/scenes/occluded_soup_can.json (six objects, the upright tomato soup can as the
// target) rendered by sim::RgbdRenderer from six hemisphere views: the detector finds a grasp above
// tau_q on the can, across its diameter, and every such grasp closes within 6 mm of the can's axis
// (the mesh is centred on its COM, which lies on the axis).
TEST(AntipodalDetector, YcbSoupCanGraspsCloseAcrossItsDiameter) {
  const ObjectCatalog catalog =
      ObjectCatalog::load(std::string(NBVGRASP_TEST_DATA_DIR) + "/objects/catalog.json");
  const sim::Scene scene = sim::load_scene(
      std::string(NBVGRASP_TEST_DATA_DIR) + "/scenes/occluded_soup_can.json", catalog);
  const sim::SceneObject& can = scene.objects.at(scene.target_index);
  Aabb mesh_box;
  for (const Vector3d& v : catalog.render_mesh(can.id).vertices) mesh_box.extend(v);
  const double diameter = mesh_box.extents().x();
  const sim::RgbdRenderer renderer(scene, catalog);
  perception::TsdfVolume tsdf(config());
  const auto& cam = config().camera;
  for (const auto& [az, el] : {std::pair{180.0, 40.0},
                               {120.0, 60.0},
                               {240.0, 60.0},
                               {0.0, 90.0},
                               {300.0, 45.0},
                               {30.0, 45.0}}) {
    const Pose T = view(az, el);
    const sim::RgbdFrame f =
        renderer.render(T, cam.intrinsics, cam.near, cam.far, sim::RenderChannels::kDepthInstance);
    tsdf.integrate(f.depth, f.intrinsics, T, config().tsdf.max_depth);
  }
  const Vector3d axis = can.T_world_object.translation();
  AntipodalDetector det;
  int good = 0;
  for (const Grasp& g : det.detect(tsdf)) {
    const Vector3d p = g.position();
    if ((p - axis).head<2>().norm() > 0.5 * diameter ||
        g.quality <= config().grasp.quality_threshold)
      continue;
    ++good;
    const Vector3d rel = Vector3d(axis.x(), axis.y(), p.z()) - p;
    EXPECT_LT((rel - rel.dot(g.closing()) * g.closing()).norm(), 0.006)
        << "grasp at " << p.transpose() << " closing " << g.closing().transpose() << " q "
        << g.quality;
    EXPECT_NEAR(g.width, diameter, 2 * voxel());
  }
  EXPECT_GT(good, 0);
}

// Every side of a 9 x 9 x 5 cm box exceeds the 8 cm stroke except the height, and closing across
// the height puts a finger into the table: no grasp at all.
TEST(AntipodalDetector, NoGraspOnABoxWiderThanTheStroke) {
  const auto tsdf =
      integrate(BoxScene{{box_on_table(0.5, 0.0, Vector3d(0.09, 0.09, 0.05))}}, top_views());
  AntipodalDetector det;
  EXPECT_TRUE(det.detect(tsdf).empty());
}

TEST(AntipodalDetector, EvaluateReportsTheContactsOfAnAlignedGrasp) {
  AntipodalDetector det;
  const GraspEvaluation e =
      det.evaluate(cube_map(), top_down_pose(Vector3d(0.505, 0.0, 0.03), Vector3d(1, 0, 0)));
  ASSERT_TRUE(e.accepted()) << to_string(e.rejection);
  // Re-centred between the contacts, which lie on the cube's x faces.
  EXPECT_NEAR(e.grasp.position().x(), 0.5, 0.004);
  EXPECT_NEAR(e.contacts[0].x(), 0.475, 0.005);
  EXPECT_NEAR(e.contacts[1].x(), 0.525, 0.005);
  EXPECT_LT(e.normals[0].x(), -0.9);
  EXPECT_GT(e.normals[1].x(), 0.9);
  EXPECT_GT(e.terms.antipodal, 0.5);
  EXPECT_DOUBLE_EQ(e.terms.width, 1.0);
  EXPECT_GT(e.grasp.quality, 0.7);
}

TEST(AntipodalDetector, GraspIntoTheTableIsRejected) {
  AntipodalDetector det;
  // TCP 5 mm above the table: the finger tips (9.5 mm beyond the TCP) would be in it.
  const GraspEvaluation low =
      det.evaluate(cube_map(), top_down_pose(Vector3d(0.5, 0.0, 0.005), Vector3d(1, 0, 0)));
  EXPECT_EQ(low.rejection, GraspRejection::kTable);
  // A side grasp whose palm (6 cm tall) reaches below the table.
  const GraspEvaluation side = det.evaluate(
      cube_map(), grasp_pose(Vector3d(0.5, 0.0, 0.02), Vector3d(1, 0, 0), Vector3d(0, 1, 0)));
  EXPECT_EQ(side.rejection, GraspRejection::kTable);
  // Control: the same top-down grasp higher up is fine.
  EXPECT_TRUE(det.evaluate(cube_map(), top_down_pose(Vector3d(0.5, 0.0, 0.03), Vector3d(1, 0, 0)))
                  .accepted());
}

TEST(AntipodalDetector, GraspWithAFingerInUnobservedSpaceIsRejected) {
  const BoxScene scene{{box_on_table(0.5, 0.0, Vector3d(0.05, 0.05, 0.05))}};
  // One view from the robot side: the table behind the cube (+x) is in its shadow.
  const auto one_view = integrate(scene, {view(180, 40)});
  const Pose across_x = top_down_pose(Vector3d(0.5, 0.0, 0.03), Vector3d(1, 0, 0));
  AntipodalDetector det;
  EXPECT_EQ(det.evaluate(one_view, across_x).rejection, GraspRejection::kUnobserved);
  // The detector returns no grasp with a finger in the shadow either.
  for (const Grasp& g : det.detect(one_view))
    for (int side = -1; side <= 1; side += 2) {
      const Vector3d finger = g.position() + side * 0.045 * g.closing();
      EXPECT_FALSE(finger.x() > 0.53 && std::abs(finger.y()) < 0.02 && finger.z() < 0.05)
          << "finger in the shadow at " << finger.transpose();
    }
  // Once the shadow has been observed the same grasp is accepted.
  auto views = top_views();
  views.push_back(view(180, 40));
  EXPECT_TRUE(det.evaluate(integrate(scene, views), across_x).accepted());
}

TEST(AntipodalDetector, GraspBetweenTwoCloseBoxesCollides) {
  // Two cubes 2 cm apart along x: an open finger (4 cm from the centre) lands in the neighbour.
  const BoxScene scene{{box_on_table(0.47, 0.0, Vector3d(0.04, 0.04, 0.05)),
                        box_on_table(0.53, 0.0, Vector3d(0.04, 0.04, 0.05))}};
  const auto tsdf = integrate(scene, top_views());
  AntipodalDetector det;
  const GraspEvaluation e =
      det.evaluate(tsdf, top_down_pose(Vector3d(0.47, 0.0, 0.03), Vector3d(1, 0, 0)));
  EXPECT_TRUE(e.rejection == GraspRejection::kCollision || e.rejection == GraspRejection::kGap)
      << to_string(e.rejection);
  // Closing along y, away from the neighbour, works.
  EXPECT_TRUE(
      det.evaluate(tsdf, top_down_pose(Vector3d(0.47, 0.0, 0.03), Vector3d(0, 1, 0))).accepted());
}

// Ground truth check of every grasp in a cluttered scene of YCB-sized boxes: the open hand (palm,
// camera, fingers at full opening, swept back to the pregrasp) is clear of the true boxes and the
// table (2 mm tolerance for the 7.5 mm map), the TCP lies inside exactly one box, and the reported
// width matches that box's extent along the closing line within 2 voxels: oblique views write
// negative values into the voxels just outside a face that lie within the truncation distance
// behind the top edge, which fattens objects by up to a voxel per side in the map (measured up to
// 12 mm in width here).
TEST(AntipodalDetector, GraspsAreCollisionFreeAgainstGroundTruthClutter) {
  const BoxScene scene{
      {box_on_table(0.44, -0.06, Vector3d(0.05, 0.09, 0.17)),   // sugar box
       box_on_table(0.55, 0.02, Vector3d(0.065, 0.065, 0.10)),  // can-sized
       box_on_table(0.45, 0.07, Vector3d(0.06, 0.06, 0.05)),    // lemon-sized
       box_on_table(0.58, -0.09, Vector3d(0.035, 0.11, 0.09)),  // pudding box on its side
       box_on_table(0.60, 0.10, Vector3d(0.04, 0.04, 0.04))}};
  const auto tsdf = integrate(scene, top_views());
  AntipodalDetector det;
  const auto grasps = det.detect(tsdf);
  ASSERT_GE(grasps.size(), 5u);
  const HandModel& hand = det.options().hand;
  const double tol = 0.002;
  auto penetrates = [&](const Vector3d& p) {
    if (p.z() < -tol) return true;
    for (const Aabb& b : scene.boxes)
      if ((p.array() > b.min.array() + tol).all() && (p.array() < b.max.array() - tol).all())
        return true;
    return false;
  };
  for (const Grasp& g : grasps) {
    std::vector<Aabb> parts = hand.parts(hand.max_width);
    for (Aabb& part : parts) part.min.z() -= det.options().approach_sweep;
    for (const Aabb& part : parts) {
      const Vector3d e = part.extents();
      const int nx = static_cast<int>(e.x() / 0.002) + 2, ny = static_cast<int>(e.y() / 0.002) + 2,
                nz = static_cast<int>(e.z() / 0.002) + 2;
      bool hit = false;
      for (int i = 0; i < nx && !hit; ++i)
        for (int j = 0; j < ny && !hit; ++j)
          for (int k = 0; k < nz && !hit; ++k) {
            const Vector3d local = part.min + Vector3d(e.x() * i / (nx - 1), e.y() * j / (ny - 1),
                                                       e.z() * k / (nz - 1));
            hit = penetrates(g.pose * local);
          }
      EXPECT_FALSE(hit) << "hand part [" << part.min.transpose() << "]..[" << part.max.transpose()
                        << "] hits the scene for the grasp at " << g.position().transpose() << " q "
                        << g.quality;
    }
    int inside = 0;
    for (const Aabb& b : scene.boxes) {
      if (!b.contains(g.position())) continue;
      ++inside;
      double t0, t1;
      ASSERT_TRUE(b.intersect_ray(g.position(), g.closing(), &t0, &t1));
      EXPECT_NEAR(t1 - t0, g.width, 2 * voxel()) << "grasp at " << g.position().transpose();
    }
    EXPECT_EQ(inside, 1) << "grasp at " << g.position().transpose();
  }
}

TEST(AntipodalDetector, RejectsPosesOutsideMaterialAndInvalidPoses) {
  AntipodalDetector det;
  EXPECT_EQ(det.evaluate(cube_map(), top_down_pose(Vector3d(0.6, 0.1, 0.03), Vector3d(1, 0, 0)))
                .rejection,
            GraspRejection::kNoContact);
  Pose bad = Pose::Identity();
  bad.linear()(0, 0) = 2.0;
  EXPECT_THROW(det.evaluate(cube_map(), bad), InputError);
}

// ---------------------------------------------------------------------------------------------------
// Semantic grasp filter (eq. 6).

Grasp grasp_at(const Vector3d& p, double q) {
  return Grasp{top_down_pose(p, Vector3d(1, 0, 0)), 0.05, q};
}

TEST(GraspFilter, KeepsQualityAboveThresholdInsideTheBox) {
  const GraspFilter filter(0.7);
  const Aabb box(Vector3d(0, 0, 0), Vector3d(1, 1, 1));
  const std::vector<Grasp> grasps{grasp_at({0.5, 0.5, 0.5}, 0.8), grasp_at({0.5, 0.5, 0.5}, 0.7),
                                  grasp_at({1.5, 0.5, 0.5}, 0.95), grasp_at({1.0, 1.0, 1.0}, 0.9),
                                  grasp_at({0.2, 0.2, 0.2}, 0.75)};
  const auto kept = filter.filter(grasps, box);
  ASSERT_EQ(kept.size(),
            3u);  // q = 0.7 is not > tau_q; (1.5, ..) is outside; (1, 1, 1) is on a face
  EXPECT_DOUBLE_EQ(kept[0].quality, 0.9);
  EXPECT_DOUBLE_EQ(kept[1].quality, 0.8);
  EXPECT_DOUBLE_EQ(kept[2].quality, 0.75);
  const auto best = filter.best(grasps, box);
  ASSERT_TRUE(best.has_value());
  EXPECT_DOUBLE_EQ(best->quality, 0.9);
}

TEST(GraspFilter, EmptyBoxKeepsNothingAndThresholdIsValidated) {
  const GraspFilter filter(0.5);
  const std::vector<Grasp> grasps{grasp_at({0.5, 0.0, 0.05}, 0.9)};
  EXPECT_TRUE(filter.filter(grasps, target_region(config().grid(), VoxelBox())).empty());
  EXPECT_FALSE(filter.best(grasps, Aabb()).has_value());
  EXPECT_THROW(GraspFilter(1.5), ConfigError);
  EXPECT_THROW(GraspFilter(-0.1), ConfigError);
  EXPECT_DOUBLE_EQ(GraspFilter(config().grasp).quality_threshold(), 0.7);
}

TEST(GraspFilter, TargetRegionIsTheWorldBoxOfBt) {
  const GridSpec grid = config().grid();
  VoxelBox b;
  b.extend(VoxelIndex(10, 20, 7));
  b.extend(VoxelIndex(12, 21, 9));
  const Aabb r = target_region(grid, b);
  EXPECT_TRUE(
      r.min.isApprox(grid.voxel_center(VoxelIndex(10, 20, 7)) - Vector3d::Constant(0.5 * voxel())));
  EXPECT_TRUE(
      r.max.isApprox(grid.voxel_center(VoxelIndex(12, 21, 9)) + Vector3d::Constant(0.5 * voxel())));
}

// A target next to an occluder: the detector finds grasps on both; the filter keeps only the
// target's.
TEST(GraspFilter, KeepsOnlyGraspsOnTheTargetNextToAnOccluder) {
  const Aabb target = box_on_table(0.46, 0.05, Vector3d(0.05, 0.05, 0.05));
  const Aabb occluder = box_on_table(0.54, -0.03, Vector3d(0.05, 0.05, 0.08));
  const auto tsdf = integrate(BoxScene{{target, occluder}}, top_views());
  AntipodalDetector det;
  const auto grasps = det.detect(tsdf);
  auto on = [](const Aabb& b, const Grasp& g) { return b.contains(g.position()); };
  int on_target = 0, on_occluder = 0;
  for (const Grasp& g : grasps) {
    on_target += on(target, g);
    on_occluder += on(occluder, g);
  }
  ASSERT_GT(on_target, 0);
  ASSERT_GT(on_occluder, 0);  // otherwise the filter would have nothing to remove

  // B_t: the voxels overlapping the target (what the semantic grid labels from its surface).
  const GridSpec grid = tsdf.grid();
  VoxelBox b_t;
  b_t.extend(grid.voxel_of(target.min + Vector3d::Constant(1e-6)));
  b_t.extend(grid.voxel_of(target.max - Vector3d::Constant(1e-6)));
  const Aabb region = target_region(grid, b_t);
  const GraspFilter filter(0.0);
  const auto kept = filter.filter(grasps, region);
  ASSERT_FALSE(kept.empty());
  for (const Grasp& g : kept) {
    EXPECT_TRUE(region.contains(g.position()));
    EXPECT_FALSE(on(occluder, g));
  }
  EXPECT_EQ(filter.best(grasps, region)->quality, kept.front().quality);
}

// The target-contact check (grasp.target_contact_voxels): a patch of target-labelled voxels seen
// from straight above, and grasps whose contacts lie in it, next to it or away from it.
struct LabelledPatch {
  perception::SemanticGrid semantics{config().grid()};
  VoxelBox box;
  int label = 0;
};

LabelledPatch labelled_patch() {
  LabelledPatch out;
  perception::Observation obs;
  obs.T_world_camera =
      look_at(Vector3d(0.5, 0.0, 1.03), Vector3d(0.5, 0.0, 0.0), Vector3d::UnitX());
  obs.depth = DepthImage(obs.intrinsics.width, obs.intrinsics.height, 1.0f);  // the plane z = 3 cm
  Mask mask(obs.depth.width, obs.depth.height, 0);
  for (int v = 230; v < 250; ++v)
    for (int u = 310; u < 330; ++u) mask.at(u, v) = 1;
  out.semantics.integrate(obs, {{"lemon", 0.9, mask}}, 0.3);
  out.box = out.semantics.bounding_box("lemon");
  out.label = out.semantics.find_label("lemon");
  return out;
}

// A top-down grasp closing along world x whose +x contact lies at the centre of voxel `v`.
Grasp grasp_with_contact_at(const GridSpec& grid, const VoxelIndex& v) {
  const double width = 0.05;
  return Grasp{top_down_pose(grid.voxel_center(v) - Vector3d(0.5 * width, 0, 0), Vector3d(1, 0, 0)),
               width, 0.9};
}

TEST(TargetContact, ContactInALabelledVoxelTouchesTheTarget) {
  const LabelledPatch p = labelled_patch();
  ASSERT_FALSE(p.box.empty());
  ASSERT_EQ(p.box.lo.z(), p.box.hi.z());  // one layer: the plane
  const VoxelIndex centre = (p.box.lo + p.box.hi) / 2;
  ASSERT_EQ(p.semantics.label(centre), p.label);
  EXPECT_TRUE(
      touches_label(grasp_with_contact_at(p.semantics.grid(), centre), p.semantics, p.label, 0));
}

TEST(TargetContact, ContactNextToThePatchNeedsARadiusOfOneVoxel) {
  const LabelledPatch p = labelled_patch();
  // One voxel above the patch (the other contact, 5 cm along -x, is off the patch as well).
  const VoxelIndex above = (p.box.lo + p.box.hi) / 2 + VoxelIndex(0, 0, 1);
  const Grasp g = grasp_with_contact_at(p.semantics.grid(), above);
  EXPECT_FALSE(touches_label(g, p.semantics, p.label, 0));
  EXPECT_TRUE(touches_label(g, p.semantics, p.label, 1));
}

TEST(TargetContact, GraspAwayFromThePatchIsDropped) {
  const LabelledPatch p = labelled_patch();
  const VoxelIndex far = p.box.hi + VoxelIndex(12, 0, 3);
  const Grasp off = grasp_with_contact_at(p.semantics.grid(), far);
  const Grasp on = grasp_with_contact_at(p.semantics.grid(), p.box.lo);
  EXPECT_FALSE(touches_label(off, p.semantics, p.label, 2));
  const std::vector<Grasp> kept = keep_touching_label({off, on, off, on}, p.semantics, p.label, 0);
  ASSERT_EQ(kept.size(), 2u);
  for (const Grasp& g : kept) EXPECT_TRUE(g.pose.isApprox(on.pose));
}

TEST(TargetContact, UnlabelledClassOrNegativeRadiusTouchesNothing) {
  const LabelledPatch p = labelled_patch();
  const Grasp g = grasp_with_contact_at(p.semantics.grid(), p.box.lo);
  EXPECT_FALSE(touches_label(g, p.semantics, 0, 3));  // label 0: unlabelled voxels
  EXPECT_FALSE(touches_label(g, p.semantics, p.semantics.find_label("mug"), 3));
  EXPECT_FALSE(touches_label(g, p.semantics, p.label, -1));
}

// ---------------------------------------------------------------------------------------------------
// Stability window.

const Vector3d kA(0.50, 0.00, 0.03);
const Vector3d kB(0.55, 0.05, 0.03);  // far from A

TEST(StabilityWindow, WindowOfOneExecutesAtOnce) {
  StabilityWindow w(1, 2 * voxel());
  EXPECT_FALSE(w.ready());
  EXPECT_TRUE(w.update({grasp_at(kA, 0.9)}));
  EXPECT_EQ(w.support(), 1);
  ASSERT_TRUE(w.candidate().has_value());
  EXPECT_TRUE(w.candidate()->position().isApprox(kA));
}

TEST(StabilityWindow, WindowOfFiveNeedsFiveSupportingViews) {
  StabilityWindow w(5, 2 * voxel());
  for (int i = 0; i < 4; ++i) {
    // Small jitter below the radius still supports.
    EXPECT_FALSE(w.update({grasp_at(kA + Vector3d(0.003 * (i % 2), 0.0, 0.0), 0.8)}));
    EXPECT_EQ(w.support(), i + 1);
  }
  EXPECT_TRUE(w.update({grasp_at(kA, 0.8)}));
  EXPECT_EQ(w.support(), 5);
  EXPECT_EQ(w.views(), 5);
}

TEST(StabilityWindow, JumpInPositionResets) {
  StabilityWindow w(5, 2 * voxel());
  for (int i = 0; i < 3; ++i) w.update({grasp_at(kA, 0.8)});
  EXPECT_EQ(w.support(), 3);
  EXPECT_FALSE(w.update({grasp_at(kB, 0.9)}));
  EXPECT_EQ(w.support(), 1);
  for (int i = 0; i < 3; ++i) EXPECT_FALSE(w.update({grasp_at(kB, 0.9)}));
  EXPECT_TRUE(w.update({grasp_at(kB, 0.9)}));  // the fifth view at B
}

TEST(StabilityWindow, RadiusIsTheSupportBoundary) {
  StabilityWindow w(2, 0.015);
  w.update({grasp_at(kA, 0.8)});
  EXPECT_FALSE(w.update({grasp_at(kA + Vector3d(0.0151, 0, 0), 0.8)}));
  EXPECT_TRUE(w.update({grasp_at(kA + Vector3d(0.0151 + 0.0149, 0, 0), 0.8)}));
}

TEST(StabilityWindow, AnyValidGraspOfAViewSupportsNotOnlyItsBest) {
  StabilityWindow w(3, 2 * voxel());
  w.update({grasp_at(kB, 0.95), grasp_at(kA, 0.75)});  // best at B, A also valid
  w.update({grasp_at(kB, 0.95), grasp_at(kA, 0.75)});
  EXPECT_TRUE(w.update({grasp_at(kA, 0.9)}));  // A was valid in all three views
  EXPECT_TRUE(w.candidate()->position().isApprox(kA));
}

TEST(StabilityWindow, ViewWithoutGraspBreaksConsecutiveSupport) {
  StabilityWindow w(3, 2 * voxel());
  w.update({grasp_at(kA, 0.8)});
  w.update({grasp_at(kA, 0.8)});
  EXPECT_FALSE(w.update({}));
  EXPECT_FALSE(w.candidate().has_value());
  EXPECT_EQ(w.support(), 0);
  EXPECT_FALSE(w.update({grasp_at(kA, 0.8)}));
  EXPECT_EQ(w.support(), 1);
}

TEST(StabilityWindow, NonConsecutiveCountsEverySupportingView) {
  StabilityWindow w(3, 2 * voxel(), /*consecutive=*/false);
  w.update({grasp_at(kA, 0.8)});
  w.update({});
  w.update({grasp_at(kB, 0.8)});
  EXPECT_FALSE(w.update({grasp_at(kA, 0.8)}));
  EXPECT_EQ(w.support(), 2);
  EXPECT_TRUE(w.update({grasp_at(kA, 0.8)}));
  w.reset();
  EXPECT_EQ(w.views(), 0);
  EXPECT_FALSE(w.ready());
}

TEST(StabilityWindow, ConfigConstructionAndValidation) {
  GraspConfig cfg;
  const StabilityWindow w(cfg, voxel());
  EXPECT_EQ(w.window(), 5);
  EXPECT_DOUBLE_EQ(w.radius(), 2.0 * voxel());
  EXPECT_TRUE(w.consecutive());
  EXPECT_THROW(StabilityWindow(0, 0.01), ConfigError);
  EXPECT_THROW(StabilityWindow(3, -1.0), ConfigError);
  EXPECT_THROW(StabilityWindow(3, std::nan("")), ConfigError);
}

TEST(StabilityWindowQualityRule, NeedsTheBestGraspsVoxelInEachOfTheLastTTicks) {
  const GridSpec grid(Vector3d(0.35, -0.15, -0.05), 0.3, 40);
  StabilityWindow w(3, grid, 0.7);
  EXPECT_EQ(w.rule(), StabilityWindow::Rule::kQuality);
  const Vector3d kA = grid.voxel_center(grid.voxel_of(Vector3d(0.50, 0.00, 0.03)));
  const Vector3d jitter(0.001, 0.0, 0.0);  // same voxel
  EXPECT_FALSE(w.update({grasp_at(kA, 0.8)}));
  EXPECT_FALSE(w.update({grasp_at(kA + jitter, 0.8)}));
  EXPECT_TRUE(w.update({grasp_at(kA, 0.9)}));
  EXPECT_EQ(w.support(), 3);
  // A grasp one voxel away does not support (the position rule's 2-voxel radius would).
  EXPECT_FALSE(w.update({grasp_at(kA + Vector3d(grid.voxel_size(), 0, 0), 0.9)}));
  EXPECT_EQ(w.support(), 1);
}

TEST(StabilityWindowQualityRule, MeanQualityMustExceedTheThreshold) {
  const GridSpec grid(Vector3d(0.35, -0.15, -0.05), 0.3, 40);
  StabilityWindow w(2, grid, 0.85);
  w.update({grasp_at(kA, 0.8)});
  EXPECT_FALSE(w.update({grasp_at(kA, 0.85)}));  // mean 0.825
  EXPECT_EQ(w.support(), 2);
  EXPECT_TRUE(w.update({grasp_at(kA, 0.95)}));  // mean of the last two: 0.9
}

TEST(StabilityWindowQualityRule, ComesFromTheConfigAndUnknownRulesThrow) {
  GraspConfig cfg;
  cfg.stability_rule = "quality";
  const GridSpec grid(Vector3d(0.35, -0.15, -0.05), 0.3, 40);
  EXPECT_EQ(StabilityWindow(cfg, grid).rule(), StabilityWindow::Rule::kQuality);
  cfg.stability_rule = "position";
  EXPECT_EQ(StabilityWindow(cfg, grid).rule(), StabilityWindow::Rule::kPosition);
  cfg.stability_rule = "majority";
  EXPECT_THROW(StabilityWindow(cfg, grid), ConfigError);
  EXPECT_STREQ(to_string(StabilityWindow::Rule::kQuality), "quality");
}

}  // namespace
}  // namespace nbvgrasp::grasp
