#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "nbvgrasp/core/camera.hpp"
#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/mesh_io.hpp"
#include "nbvgrasp/core/npy.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/core/rng.hpp"
#include "nbvgrasp/core/triangle_mesh.hpp"
#include "nbvgrasp/core/voxel_grid.hpp"
#include "test_shapes.hpp"

namespace nbvgrasp {
namespace {

std::string temp_path(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / "nbvgrasp_core_test";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

// --- camera ---------------------------------------------------------------------------------

TEST(PinholeIntrinsics, ProjectBackProjectRoundTrip) {
  PinholeIntrinsics K;
  for (double u : {0.0, 100.25, 319.5, 639.0})
    for (double v : {0.0, 236.4, 479.0})
      for (double z : {0.2, 0.5, 1.7}) {
        const Eigen::Vector2d uv = K.project(K.back_project(u, v, z));
        EXPECT_NEAR(uv.x(), u, 1e-9);
        EXPECT_NEAR(uv.y(), v, 1e-9);
      }
}

TEST(PinholeIntrinsics, OpticalAxisProjectsToPrincipalPoint) {
  PinholeIntrinsics K;
  const Eigen::Vector2d uv = K.project(Eigen::Vector3d(0, 0, 0.7));
  EXPECT_DOUBLE_EQ(uv.x(), K.cx);
  EXPECT_DOUBLE_EQ(uv.y(), K.cy);
}

TEST(PinholeIntrinsics, ScaledKeepsPixelCentreConvention) {
  PinholeIntrinsics K;
  K.cx = 319.5;
  K.cy = 239.5;
  const PinholeIntrinsics q = K.scaled(0.25);
  EXPECT_EQ(q.width, 160);
  EXPECT_EQ(q.height, 120);
  EXPECT_DOUBLE_EQ(q.cx, 79.5);
  EXPECT_DOUBLE_EQ(q.cy, 59.5);
}

TEST(PinholeIntrinsics, RejectsBadValues) {
  PinholeIntrinsics K;
  K.fx = -1;
  EXPECT_THROW(K.validate(), InputError);
  K = PinholeIntrinsics();
  K.width = 0;
  EXPECT_THROW(K.validate(), InputError);
}

// --- poses ----------------------------------------------------------------------------------

TEST(LookAt, OpticalAxisPointsAtTarget) {
  const Eigen::Vector3d eye(0.2, -0.3, 0.5), target(0.5, 0.0, 0.1);
  const Pose T = look_at(eye, target);
  EXPECT_TRUE(is_valid_pose(T));
  EXPECT_LT((T.translation() - eye).norm(), 1e-12);
  const Eigen::Vector3d z = T.linear().col(2);
  EXPECT_LT((z - (target - eye).normalized()).norm(), 1e-12);
  // Image down (+y) has a negative world-z component: the image is upright.
  EXPECT_LT(T.linear().col(1).z(), 0.0);
  // The target projects onto the optical axis.
  const Eigen::Vector3d p = T.inverse() * target;
  EXPECT_NEAR(p.x(), 0.0, 1e-12);
  EXPECT_NEAR(p.y(), 0.0, 1e-12);
  EXPECT_GT(p.z(), 0.0);
}

TEST(LookAt, StraightDownIsValid) {
  const Pose T = look_at(Eigen::Vector3d(0.5, 0, 0.55), Eigen::Vector3d(0.5, 0, 0.1));
  EXPECT_TRUE(is_valid_pose(T));
  EXPECT_NEAR(T.linear().col(2).z(), -1.0, 1e-12);
}

TEST(LookAt, CoincidentEyeAndTargetThrows) {
  EXPECT_THROW(look_at(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()), InputError);
}

TEST(PoseText, ParseFormatRoundTrip) {
  const Pose T = look_at(Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Vector3d(0.5, 0, 0.1));
  const Pose U = parse_pose(format_pose(T));
  EXPECT_LT(translation_distance(T, U), 1e-12);
  EXPECT_LT(rotation_distance(T, U), 1e-9);
}

TEST(PoseText, RejectsNonUnitQuaternion) { EXPECT_THROW(parse_pose("0,0,0,0,0,0,2"), InputError); }

TEST(PoseText, RejectsWrongCountAndNaN) {
  EXPECT_THROW(parse_pose("0,0,0,0,0,1"), InputError);
  EXPECT_THROW(parse_pose("0,0,nan,0,0,0,1"), InputError);
  EXPECT_THROW(parse_pose("0,0,x,0,0,0,1"), InputError);
}

TEST(Interpolate, EndpointsAndMidpoint) {
  const Pose a = look_at(Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0.5, 0, 0));
  const Pose b = look_at(Eigen::Vector3d(1, 1, 1), Eigen::Vector3d(0.5, 0, 0));
  EXPECT_LT(translation_distance(interpolate(a, b, 0.0), a), 1e-12);
  EXPECT_LT(rotation_distance(interpolate(a, b, 1.0), b), 1e-9);
  const Pose m = interpolate(a, b, 0.5);
  EXPECT_NEAR(rotation_distance(a, m), 0.5 * rotation_distance(a, b), 1e-9);
}

// --- grid -----------------------------------------------------------------------------------

TEST(GridSpec, IndexingAtBorders) {
  const GridSpec g(Eigen::Vector3d(0.35, -0.15, -0.05), 0.3, 40);
  EXPECT_DOUBLE_EQ(g.voxel_size(), 0.0075);
  EXPECT_EQ(g.voxel_of(Eigen::Vector3d(0.35, -0.15, -0.05)), VoxelIndex(0, 0, 0));
  EXPECT_EQ(g.voxel_of(Eigen::Vector3d(0.65 - 1e-9, 0.15 - 1e-9, 0.25 - 1e-9)),
            VoxelIndex(39, 39, 39));
  // The max face belongs to the next (out-of-bounds) voxel: half-open voxels.
  EXPECT_FALSE(g.in_bounds(g.voxel_of(Eigen::Vector3d(0.65, 0.0, 0.1))));
  EXPECT_FALSE(g.in_bounds(g.voxel_of(Eigen::Vector3d(0.35 - 1e-9, 0.0, 0.1))));
  EXPECT_EQ(g.voxel_of(g.voxel_center(VoxelIndex(7, 0, 39))), VoxelIndex(7, 0, 39));
}

TEST(GridSpec, LinearIndexIsCOrder) {
  const GridSpec g(Eigen::Vector3d::Zero(), 1.0, 5);
  EXPECT_EQ(g.linear(VoxelIndex(0, 0, 1)), 1u);
  EXPECT_EQ(g.linear(VoxelIndex(0, 1, 0)), 5u);
  EXPECT_EQ(g.linear(VoxelIndex(1, 0, 0)), 25u);
  for (std::size_t i = 0; i < g.voxel_count(); ++i) EXPECT_EQ(g.linear(g.unlinear(i)), i);
}

TEST(GridSpec, RejectsBadParameters) {
  EXPECT_THROW(GridSpec(Eigen::Vector3d::Zero(), 0.0, 40), InputError);
  EXPECT_THROW(GridSpec(Eigen::Vector3d::Zero(), 0.3, 0), InputError);
  EXPECT_THROW(GridSpec(Eigen::Vector3d(NAN, 0, 0), 0.3, 40), InputError);
}

TEST(VoxelBox, EmptyGrowAndCount) {
  VoxelBox b;
  EXPECT_TRUE(b.empty());
  EXPECT_EQ(b.count(), 0);
  b.extend(VoxelIndex(2, 3, 4));
  EXPECT_EQ(b.count(), 1);
  b.extend(VoxelIndex(4, 3, 5));
  EXPECT_EQ(b.count(), 3 * 1 * 2);
  EXPECT_TRUE(b.contains(VoxelIndex(3, 3, 5)));
  EXPECT_FALSE(b.contains(VoxelIndex(3, 4, 5)));
}

TEST(Aabb, GrownMovesEveryFaceOutAndKeepsEmptyBoxesEmpty) {
  const Aabb b = Aabb(Eigen::Vector3d(0.0, 1.0, 2.0), Eigen::Vector3d(1.0, 2.0, 3.0)).grown(0.5);
  EXPECT_TRUE(b.min.isApprox(Eigen::Vector3d(-0.5, 0.5, 1.5)));
  EXPECT_TRUE(b.max.isApprox(Eigen::Vector3d(1.5, 2.5, 3.5)));
  EXPECT_TRUE(Aabb().grown(1.0).empty());
}

TEST(Aabb, RayIntersection) {
  const Aabb box(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones());
  double t0, t1;
  ASSERT_TRUE(box.intersect_ray(Eigen::Vector3d(-1, 0.5, 0.5), Eigen::Vector3d(1, 0, 0), &t0, &t1));
  EXPECT_DOUBLE_EQ(t0, 1.0);
  EXPECT_DOUBLE_EQ(t1, 2.0);
  EXPECT_FALSE(box.intersect_ray(Eigen::Vector3d(-1, 2, 0.5), Eigen::Vector3d(1, 0, 0), &t0, &t1));
}

// --- rng ------------------------------------------------------------------------------------

TEST(Rng, SameSeedSameStream) {
  Rng a = make_rng(42, "scene"), b = make_rng(42, "scene"), c = make_rng(42, "noise");
  const auto xa = a(), xb = b(), xc = c();
  EXPECT_EQ(xa, xb);
  EXPECT_NE(xa, xc);
}

TEST(Rng, NormalAndGammaMoments) {
  Rng rng = make_rng(7, "moments");
  const int n = 200000;
  double s = 0, s2 = 0, g = 0, g2 = 0;
  for (int i = 0; i < n; ++i) {
    const double x = normal(rng, 1.0, 2.0);
    s += x;
    s2 += x * x;
    const double y = gamma(rng, 1000.0, 0.001);
    g += y;
    g2 += y * y;
  }
  const double mean = s / n, var = s2 / n - mean * mean;
  EXPECT_NEAR(mean, 1.0, 0.02);
  EXPECT_NEAR(std::sqrt(var), 2.0, 0.02);
  const double gm = g / n, gv = g2 / n - gm * gm;
  EXPECT_NEAR(gm, 1.0, 1e-3);                                   // k * theta
  EXPECT_NEAR(std::sqrt(gv), std::sqrt(1000.0) * 0.001, 1e-3);  // sqrt(k) * theta
}

TEST(Rng, UniformIndexInRange) {
  Rng rng = make_rng(1, "index");
  for (int i = 0; i < 1000; ++i) EXPECT_LT(uniform_index(rng, 7), 7u);
}

// --- mesh -----------------------------------------------------------------------------------

TEST(TriangleMesh, BoxTopologyAndVolume) {
  const TriangleMesh box = test::make_box(Eigen::Vector3d(0.1, 0.2, 0.3));
  const MeshTopology t = analyze_topology(box);
  EXPECT_TRUE(t.valid()) << t.describe();
  EXPECT_NEAR(box.signed_volume(), 0.006, 1e-15);
  EXPECT_NEAR(box.surface_area(), 2 * (0.02 + 0.03 + 0.06), 1e-15);
}

TEST(TriangleMesh, BoxInertiaIsAnalytic) {
  const Eigen::Vector3d s(0.05, 0.08, 0.12);
  TriangleMesh box = test::make_box(s);
  Pose shift = Pose::Identity();
  shift.translation() = Eigen::Vector3d(0.3, -0.2, 0.1);  // off-origin: the COM must be found
  box = box.transformed(shift);
  const double m = 0.4;
  const MassProperties mp = compute_mass_properties(box, m);
  EXPECT_LT((mp.com - shift.translation()).norm(), 1e-12);
  EXPECT_NEAR(mp.inertia(0, 0), m / 12 * (s.y() * s.y() + s.z() * s.z()), 1e-12);
  EXPECT_NEAR(mp.inertia(1, 1), m / 12 * (s.x() * s.x() + s.z() * s.z()), 1e-12);
  EXPECT_NEAR(mp.inertia(2, 2), m / 12 * (s.x() * s.x() + s.y() * s.y()), 1e-12);
  EXPECT_NEAR(mp.inertia(0, 1), 0.0, 1e-12);
}

TEST(TriangleMesh, OpenMeshIsNotClosed) {
  TriangleMesh box = test::make_box(Eigen::Vector3d::Ones());
  box.faces.pop_back();
  const MeshTopology t = analyze_topology(box);
  EXPECT_FALSE(t.closed());
  EXPECT_EQ(t.boundary_edges, 3u);
}

TEST(TriangleMesh, FlippedFaceIsMisoriented) {
  TriangleMesh box = test::make_box(Eigen::Vector3d::Ones());
  std::swap(box.faces[0][1], box.faces[0][2]);
  EXPECT_FALSE(analyze_topology(box).manifold());
}

TEST(TriangleMesh, InsideOutMeshHasNoMassProperties) {
  TriangleMesh box = test::make_box(Eigen::Vector3d::Ones());
  for (auto& f : box.faces) std::swap(f[1], f[2]);
  EXPECT_THROW(compute_mass_properties(box, 1.0), InputError);
}

TEST(MeshIo, PlyRoundTrip) {
  const TriangleMesh sphere = test::make_sphere(0.05, 8, 16);
  const std::string path = temp_path("sphere.ply");
  write_ply(path, sphere);
  const TriangleMesh back = read_ply(path);
  ASSERT_EQ(back.vertices.size(), sphere.vertices.size());
  ASSERT_EQ(back.faces.size(), sphere.faces.size());
  EXPECT_EQ(back.faces, sphere.faces);
  EXPECT_EQ((back.vertices[5] - sphere.vertices[5]).norm(), 0.0);
}

TEST(MeshIo, AsciiPlyAndObj) {
  const std::string ply = temp_path("tri.ply");
  std::ofstream(ply)
      << "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
         "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
         "end_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
  EXPECT_EQ(read_ply(ply).faces.size(), 2u);
  const std::string obj = temp_path("tri.obj");
  std::ofstream(obj) << "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n";
  EXPECT_EQ(read_obj(obj).faces.size(), 1u);
}

TEST(MeshIo, BadFilesNameTheFile) {
  const std::string bad = temp_path("bad.ply");
  std::ofstream(bad)
      << "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
         "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
         "end_header\n0 0 0\n1 0 0\n";
  try {
    read_ply(bad);
    FAIL() << "truncated PLY accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.ply"), std::string::npos);
  }
  EXPECT_THROW(read_ply(temp_path("missing.ply")), InputError);
  const std::string idx = temp_path("index.obj");
  std::ofstream(idx) << "v 0 0 0\nv 1 0 0\nf 1 2 9\n";
  EXPECT_THROW(read_obj(idx), InputError);
  const std::string huge = temp_path("huge.ply");
  std::ofstream(huge)
      << "ply\nformat binary_little_endian 1.0\nelement vertex 99999999999\nend_header\n";
  EXPECT_THROW(read_ply(huge), InputError);
}

TEST(Npy, RoundTripKeepsShapeAndValues) {
  std::vector<float> data(2 * 3 * 4);
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = static_cast<float>(i) * 0.5f;
  const std::string path = temp_path("grid.npy");
  write_npy(path, data, {2, 3, 4});
  std::vector<std::size_t> shape;
  EXPECT_EQ(read_npy<float>(path, &shape), data);
  EXPECT_EQ(shape, (std::vector<std::size_t>{2, 3, 4}));
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  EXPECT_EQ(static_cast<std::size_t>(in.tellg()) % 64,
            (data.size() * 4) % 64);  // header padded to 64
}

// --- config ---------------------------------------------------------------------------------

TEST(Config, DefaultsAreThePaperTable1) {
  const Config c;
  EXPECT_DOUBLE_EQ(c.workspace.size, 0.3);
  EXPECT_EQ(c.tsdf.resolution, 40);
  EXPECT_DOUBLE_EQ(c.planner.hemisphere_radius, 0.45);
  EXPECT_DOUBLE_EQ(c.detector.confidence_threshold, 0.3);
  EXPECT_DOUBLE_EQ(c.grasp.quality_threshold, 0.7);
  EXPECT_DOUBLE_EQ(c.planner.alpha, 0.5);
  EXPECT_EQ(c.grasp.stability_window, 5);
  EXPECT_EQ(c.planner.max_views, 15);
  EXPECT_DOUBLE_EQ(c.motion.linear_velocity, 0.05);
}

TEST(Config, ShippedPaperYamlEqualsDefaults) {
  const Config c = load_config(std::string(NBVGRASP_TEST_DATA_DIR) + "/configs/paper.yaml");
  EXPECT_EQ(to_yaml(c), to_yaml(Config()));
}

TEST(Config, YamlRoundTrip) {
  Config c;
  c.planner.alpha = 0.9;
  c.grasp.stability_window = 1;
  c.camera.depth_noise = "dex";
  EXPECT_EQ(to_yaml(parse_config(to_yaml(c))), to_yaml(c));
}

TEST(Config, UnknownKeyIsNamed) {
  try {
    parse_config("planner:\n  alpah: 0.5\n", "test.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("planner.alpah"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("test.yaml"), std::string::npos);
  }
  EXPECT_THROW(parse_config("plannr:\n  alpha: 0.5\n"), ConfigError);
}

TEST(Config, WrongTypeIsNamed) {
  try {
    parse_config("tsdf:\n  resolution: forty\n");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("tsdf.resolution"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_config("planner:\n  count_unobserved: maybe\n"), ConfigError);
  EXPECT_THROW(parse_config("workspace:\n  origin: [1, 2]\n"), ConfigError);
  EXPECT_THROW(parse_config("planner:\n  alpha: .nan\n"), ConfigError);
}

TEST(Config, OutOfRangeIsNamed) {
  try {
    parse_config("planner:\n  alpha: 1.5\n");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("planner.alpha"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("[0"), std::string::npos) << e.what();
  }
  EXPECT_THROW(parse_config("camera:\n  depth_noise: perlin\n"), ConfigError);
  EXPECT_THROW(parse_config("camera:\n  near: 3.0\n"), ConfigError);                 // far <= near
  EXPECT_THROW(parse_config("grasp:\n  target_contact_voxels: -2\n"), ConfigError);  // -1 = off
  EXPECT_THROW(parse_config("grasp:\n  tilted_approaches: 17\n"), ConfigError);
  EXPECT_THROW(parse_config("grasp:\n  tilted_approach_deg: 75\n"), ConfigError);
}

TEST(Config, OverrideSetsOneKey) {
  Config c;
  apply_override(&c, "planner.alpha=0.9");
  EXPECT_DOUBLE_EQ(c.planner.alpha, 0.9);
  EXPECT_THROW(apply_override(&c, "planner.alpha=2"), ConfigError);
  EXPECT_THROW(apply_override(&c, "planner.nope=1"), ConfigError);
  EXPECT_THROW(apply_override(&c, "alpha"), ConfigError);
}

TEST(Config, MissingFileIsAnError) {
  EXPECT_THROW(load_config("/nonexistent/paper.yaml"), ConfigError);
}

TEST(Config, InvalidYamlNamesTheLine) {
  try {
    parse_config("planner:\n  alpha: [0.5\n", "broken.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("broken.yaml"), std::string::npos);
  }
}

// --- catalog --------------------------------------------------------------------------------

class CommittedCatalog : public ::testing::Test {
 protected:
  std::string path_ = std::string(NBVGRASP_TEST_DATA_DIR) + "/objects/catalog.json";
};

TEST_F(CommittedCatalog, LoadsAboutTwentyObjects) {
  const ObjectCatalog catalog = ObjectCatalog::load(path_);
  EXPECT_GE(catalog.size(), 20u);
  EXPECT_EQ(catalog.get("005_tomato_soup_can").class_name, "tomato soup can");
}

TEST_F(CommittedCatalog, EveryObjectPassesTheCheck) {
  const ObjectCatalog catalog = ObjectCatalog::load(path_);
  for (const auto& r : check_catalog(catalog))
    EXPECT_TRUE(r.ok) << r.id << ": " << r.file << ": " << r.problem;
}

TEST_F(CommittedCatalog, CollisionMeshesAreSmallAndCentred) {
  const ObjectCatalog catalog = ObjectCatalog::load(path_);
  for (const auto& id : catalog.ids()) {
    const TriangleMesh& m = catalog.collision_mesh(id);
    EXPECT_LE(m.faces.size(), 1500u) << id;
    // Re-centred on the centre of mass: the render mesh's COM is the origin.
    const MassProperties mp =
        compute_mass_properties(catalog.render_mesh(id), catalog.get(id).mass);
    EXPECT_LT(mp.com.norm(), 1e-6) << id;
  }
}

TEST(ObjectCatalog, UnknownIdListsKnownOnes) {
  ObjectCatalog c;
  ObjectInfo info;
  info.id = "box";
  c.add(info);
  try {
    c.get("ball");
    FAIL();
  } catch (const NotFoundError& e) {
    EXPECT_NE(std::string(e.what()).find("box"), std::string::npos);
  }
}

TEST(ObjectCatalog, CheckNamesTheBadFile) {
  const auto dir = std::filesystem::path(temp_path("catalog"));
  std::filesystem::create_directories(dir);
  ObjectCatalog c;
  c.set_directory(dir.string());
  ObjectInfo info;
  info.id = "open_box";
  info.class_name = "box";
  info.mass = 0.1;
  info.inertia = Eigen::Matrix3d::Identity() * 1e-4;
  info.render_mesh = "open_box.render.ply";
  info.collision_mesh = "open_box.collision.ply";
  c.add(info);
  TriangleMesh box = test::make_box(Eigen::Vector3d::Constant(0.05));
  write_ply((dir / info.render_mesh).string(), box);
  box.faces.pop_back();
  write_ply((dir / info.collision_mesh).string(), box);
  c.save((dir / "catalog.json").string());
  const auto results = check_catalog(ObjectCatalog::load((dir / "catalog.json").string()));
  ASSERT_EQ(results.size(), 1u);
  EXPECT_FALSE(results[0].ok);
  EXPECT_NE(results[0].file.find("open_box.collision.ply"), std::string::npos);
}

TEST(ObjectCatalog, MalformedJsonIsAnError) {
  const std::string path = temp_path("bad_catalog.json");
  std::ofstream(path) << "{\"objects\": [{\"id\": \"x\", \"class\": \"x\", \"mass\": \"heavy\"}]}";
  try {
    ObjectCatalog::load(path);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("mass"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace nbvgrasp

namespace nbvgrasp {
namespace {

TEST(HemisphereView, InitialViewIsOnTheRobotSideLookingAtTheCentre) {
  const Eigen::Vector3d c(0.5, 0.0, 0.1);
  const Pose T = hemisphere_view(c, 0.45, deg_to_rad(180), deg_to_rad(40));
  EXPECT_NEAR((T.translation() - c).norm(), 0.45, 1e-12);
  EXPECT_LT(T.translation().x(), c.x());
  EXPECT_NEAR(T.translation().z() - c.z(), 0.45 * std::sin(deg_to_rad(40)), 1e-12);
  EXPECT_LT((T.linear().col(2) - (c - T.translation()).normalized()).norm(), 1e-12);
}

TEST(HemisphereView, TopViewLooksStraightDown) {
  const Pose T =
      hemisphere_view(Eigen::Vector3d(0.5, 0, 0.1), 0.45, deg_to_rad(180), deg_to_rad(90));
  EXPECT_TRUE(is_valid_pose(T));
  EXPECT_NEAR(T.linear().col(2).z(), -1.0, 1e-9);
  EXPECT_NEAR(T.translation().z(), 0.55, 1e-9);
}

}  // namespace
}  // namespace nbvgrasp
