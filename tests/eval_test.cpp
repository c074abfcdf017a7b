#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/mesh_io.hpp"
#include "nbvgrasp/eval/mesh_preparation.hpp"
#include "test_shapes.hpp"

namespace nbvgrasp::eval {
namespace {

std::filesystem::path temp_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / "nbvgrasp_eval_test" / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

TEST(MeshPreparation, MeshWithHoleBecomesClosed) {
  TriangleMesh sphere = test::make_sphere(0.04, 16, 32);
  sphere.faces.erase(sphere.faces.begin() + 100, sphere.faces.begin() + 104);  // punch a hole
  ASSERT_FALSE(analyze_topology(sphere).closed());
  const PreparedMesh p = prepare_mesh(sphere, "holed_sphere");
  EXPECT_TRUE(analyze_topology(p.render).valid()) << analyze_topology(p.render).describe();
  EXPECT_TRUE(analyze_topology(p.collision).valid());
  const double v = 4.0 / 3.0 * M_PI * 0.04 * 0.04 * 0.04;
  EXPECT_NEAR(p.render.signed_volume(), v, 0.1 * v);
}

TEST(MeshPreparation, CollisionMeshRespectsTheFaceBudget) {
  const TriangleMesh sphere = test::make_sphere(0.05, 64, 128);  // ~16k faces
  MeshPreparationOptions o;
  o.max_collision_faces = 500;
  const PreparedMesh p = prepare_mesh(sphere, "sphere", o);
  EXPECT_LE(p.collision.faces.size(), 500u);
  EXPECT_TRUE(analyze_topology(p.collision).valid());
  // Decimation keeps the shape: volume within 5% of the full mesh.
  EXPECT_NEAR(p.collision.signed_volume(), sphere.signed_volume(), 0.05 * sphere.signed_volume());
}

TEST(MeshPreparation, ClosedMeshKeepsItsDetail) {
  const TriangleMesh sphere = test::make_sphere(0.05, 32, 64);
  const PreparedMesh p = prepare_mesh(sphere, "sphere");
  EXPECT_EQ(p.render.faces.size(), sphere.faces.size());
}

TEST(MeshPreparation, DegenerateInputIsRejected) {
  TriangleMesh flat;
  flat.vertices = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  flat.faces = {{0, 1, 2}};
  EXPECT_THROW(prepare_mesh(flat, "flat"), InputError);
  EXPECT_THROW(prepare_mesh(TriangleMesh(), "empty"), InputError);
}

TEST(PrepareObjects, CubeGetsAnalyticInertiaAndIsCentred) {
  const auto raw = temp_dir("raw_cube");
  TriangleMesh cube = test::make_box(Eigen::Vector3d::Constant(0.05));
  Pose up = Pose::Identity();
  up.translation() = Eigen::Vector3d(0.01, 0.02, 0.025);  // resting on z = 0, off-centre
  write_ply((raw / "cube.ply").string(), cube.transformed(up));
  RawObject o{"cube", "cube", (raw / "cube.ply").string(), 0.2, Eigen::Vector3d(1, 0, 0), "test"};
  const auto out = temp_dir("prepared_cube");
  const PrepareReport report = prepare_objects({o}, out.string(), {});
  ASSERT_EQ(report.prepared.size(), 1u);
  const ObjectCatalog catalog = ObjectCatalog::load((out / "catalog.json").string());
  const ObjectInfo& info = catalog.get("cube");
  const double I = 0.2 / 12.0 * 2 * 0.05 * 0.05;
  EXPECT_NEAR(info.inertia(0, 0), I, 1e-9);
  EXPECT_NEAR(info.inertia(2, 2), I, 1e-9);
  EXPECT_NEAR(info.inertia(0, 1), 0.0, 1e-12);
  EXPECT_LT(info.bbox_min.norm() - std::sqrt(3.0) * 0.025, 1e-9);
  EXPECT_NEAR(info.bbox_min.z(), -0.025, 1e-9);
  EXPECT_TRUE(info.graspable);
  EXPECT_TRUE(check_catalog(catalog)[0].ok);
}

TEST(PrepareObjects, UnreadableMeshIsSkippedNotWritten) {
  const auto raw = temp_dir("raw_bad");
  std::ofstream(raw / "broken.obj") << "this is not a mesh\n";
  RawObject o{"broken", "broken", (raw / "broken.obj").string(), 0.1, Eigen::Vector3d::Zero(),
              "test"};
  const auto out = temp_dir("prepared_bad");
  const PrepareReport report = prepare_objects({o}, out.string(), {});
  EXPECT_TRUE(report.prepared.empty());
  ASSERT_EQ(report.skipped.size(), 1u);
  EXPECT_EQ(report.skipped[0].first, "broken");
  EXPECT_FALSE(std::filesystem::exists(out / "broken.render.ply"));
}

TEST(RawObjectList, MissingMassIsNamed) {
  const auto raw = temp_dir("raw_list");
  std::ofstream(raw / "objects.json") << R"([{"id": "a", "name": "a", "file": "a.obj"}])";
  try {
    read_raw_object_list(raw.string());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("mass_kg"), std::string::npos);
  }
}

}  // namespace
}  // namespace nbvgrasp::eval
