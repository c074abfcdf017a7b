// Simbody-specific checks. Simbody silently ignores unsupported shape pairs (brick-mesh,
// brick-brick, cylinder-anything produce no contact and no error), so every pair the backend relies
// on is proven to generate force here: object-table (mesh-half-space), object-object (mesh-mesh)
// and finger pad-object (mesh-mesh), plus the mesh helpers the contact model is built from.

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>

#include "nbvgrasp/backends/simbody_backend.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/physics/physics_backend.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/scene.hpp"
#include "physics_test_util.hpp"

namespace nbvgrasp {
namespace {

double max_edge(const TriangleMesh& m) {
  double e = 0.0;
  for (const auto& f : m.faces)
    for (int k = 0; k < 3; ++k)
      e = std::max(e, (m.vertices[f[k]] - m.vertices[f[(k + 1) % 3]]).norm());
  return e;
}

TEST(SimbodyMesh, RefinementKeepsAClosedManifoldAndItsVolume) {
  const TriangleMesh box = backends::box_mesh(Eigen::Vector3d(0.05, 0.03, 0.02));
  const TriangleMesh fine = backends::refine_mesh(box, 0.004, 100000);
  EXPECT_TRUE(analyze_topology(fine).valid()) << analyze_topology(fine).describe();
  EXPECT_NEAR(fine.signed_volume(), 0.05 * 0.03 * 0.02, 1e-12);
  EXPECT_NEAR(fine.surface_area(), box.surface_area(), 1e-12);
  EXPECT_LE(max_edge(fine), 0.004);
  EXPECT_GT(fine.faces.size(), 10 * box.faces.size());
}

TEST(SimbodyMesh, RefinementStopsAtTheFaceBudget) {
  const TriangleMesh box = backends::box_mesh(Eigen::Vector3d::Constant(0.1));
  const TriangleMesh fine = backends::refine_mesh(box, 1e-4, 500);
  EXPECT_LE(fine.faces.size(), 500u);
  EXPECT_GT(fine.faces.size(), 12u);
  EXPECT_TRUE(analyze_topology(fine).valid());
}

TEST(SimbodyMesh, CapsuleIsClosedWithNearlyTheAnalyticVolume) {
  for (double len : {0.0, 0.1}) {
    const TriangleMesh c = backends::capsule_mesh(0.05, len, 24, 8);
    EXPECT_TRUE(analyze_topology(c).valid()) << analyze_topology(c).describe();
    const double v = M_PI * 0.05 * 0.05 * len + 4.0 / 3.0 * M_PI * std::pow(0.05, 3);
    EXPECT_NEAR(c.signed_volume(), v, 0.05 * v) << "length " << len;
  }
}

class SimbodyContactTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    catalog_ = new ObjectCatalog(test::physics_catalog());
    model_ = new robot::PandaModel(robot::PandaModel::load_default());
  }
  static void TearDownTestSuite() {
    delete catalog_;
    delete model_;
  }
  std::unique_ptr<sim::PhysicsBackend> make(const sim::Scene& scene, bool robot = false,
                                            double gripper_width = 0.08,
                                            const backends::SimbodyOptions& options = {}) {
    scene_ = scene;
    sim::BackendSetup setup;
    setup.scene = &scene_;
    setup.catalog = catalog_;
    setup.robot = robot ? model_ : nullptr;
    setup.initial_joints = model_->ready();
    setup.initial_gripper_width = gripper_width;
    return backends::make_simbody_backend(setup, options);
  }
  // Steps both backends side by side (steps x 20 ms) and requires bit-identical object poses after
  // every step; `each_step` sees the first backend after each step.
  static void expect_same_trajectory(
      sim::PhysicsBackend& a, sim::PhysicsBackend& b, int steps,
      const std::function<void(const sim::PhysicsBackend&)>& each_step) {
    for (int k = 0; k < steps; ++k) {
      a.step(0.02);
      b.step(0.02);
      for (int i = 0; i < a.num_objects(); ++i)
        ASSERT_EQ(a.object_pose(i).matrix(), b.object_pose(i).matrix())
            << "object " << i << " at t = " << a.time();
      each_step(a);
    }
  }
  static ObjectCatalog* catalog_;
  static robot::PandaModel* model_;
  sim::Scene scene_;
};

ObjectCatalog* SimbodyContactTest::catalog_ = nullptr;
robot::PandaModel* SimbodyContactTest::model_ = nullptr;

TEST_F(SimbodyContactTest, ObjectOnTheTableGeneratesItsWeight) {
  auto b = make(test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.0251})));
  b->step(0.3);
  const double f = sim::contact_force(b->contacts(), b->table_body(), b->object_body(0));
  EXPECT_NEAR(f, 0.3 * 9.81, 0.03 * 0.3 * 9.81);
  ASSERT_FALSE(b->contacts().empty());
  for (const auto& c : b->contacts()) {
    EXPECT_GT(c.normal.z(), 0.99);
    EXPECT_GT(c.depth, 0.0);
    EXPECT_LT(c.depth, 5e-4);
  }
}

TEST_F(SimbodyContactTest, YcbMeshOnTheTableGeneratesItsWeight) {
  const std::string id = "005_tomato_soup_can";
  const ObjectInfo& info = catalog_->get(id);
  auto b =
      make(test::one_object_scene(id, test::make_pose({0.5, 0.0, 0.0005 - info.bbox_min.z()})));
  b->step(0.5);
  const double f = sim::contact_force(b->contacts(), b->table_body(), b->object_body(0));
  EXPECT_NEAR(f, info.mass * 9.81, 0.05 * info.mass * 9.81);
}

TEST_F(SimbodyContactTest, FlatHalfSpaceTrackerGivesTheSameTrajectoryAsSimbodys) {
  // Two YCB meshes dropped tilted, so that they land on edges, tip and come to rest: every step's
  // face set reaches the forces, so equal trajectories mean equal contact sets.
  const auto tilted = [](const Eigen::Vector3d& p, double yaw, const Eigen::Vector3d& axis,
                         double angle) {
    Pose T = test::make_pose(p, yaw);
    T.linear() = T.linear() * Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
    return T;
  };
  sim::Scene s = test::one_object_scene(
      "005_tomato_soup_can", tilted({0.5, 0.0, 0.08}, 0.4, Eigen::Vector3d::UnitX(), 0.7));
  s.objects.push_back(
      {"006_mustard_bottle", tilted({0.5, 0.2, 0.12}, -0.3, Eigen::Vector3d::UnitY(), 0.9)});
  backends::SimbodyOptions own;
  own.flat_half_space_tracker = false;
  auto flat = make(s);
  auto reference = make(s, false, 0.08, own);
  expect_same_trajectory(*flat, *reference, 40, [](const sim::PhysicsBackend&) {});
  EXPECT_FALSE(sim::touching(flat->contacts(), flat->table_body()).empty());
}

TEST_F(SimbodyContactTest, FlatMeshTreesGiveTheSameTrajectoryAsSimbodysObbTrees) {
  // A YCB can dropped tilted onto a YCB box lying on the table: mesh-mesh contact while it bounces
  // and settles. Equal poses at every step mean equal face sets from both tree descents.
  sim::Scene s = test::one_object_scene("003_cracker_box", test::make_pose({0.5, 0.0, 0.0}));
  Pose flat_box = test::make_pose({0.5, 0.0, 0.0});
  flat_box.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const ObjectInfo& box = catalog_->get("003_cracker_box");
  flat_box.translation().z() = 0.0005 + 0.5 * (box.bbox_max.y() - box.bbox_min.y());
  s.objects[0].T_world_object = flat_box;
  // About 1 cm above the box top: the tilted can's lowest point is ~6 cm below its centre.
  const double box_top = 2.0 * flat_box.translation().z();
  Pose can = test::make_pose({0.52, 0.01, box_top + 0.07}, 0.3);
  can.linear() = can.linear() * Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitX()).toRotationMatrix();
  s.objects.push_back({"005_tomato_soup_can", can});
  backends::SimbodyOptions obb;
  obb.flat_mesh_trees = false;
  auto flat = make(s);
  auto reference = make(s, false, 0.08, obb);
  bool touched = false;
  expect_same_trajectory(*flat, *reference, 12, [&](const sim::PhysicsBackend& b) {
    touched = touched || sim::in_contact(b.contacts(), b.object_body(0), b.object_body(1));
  });
  EXPECT_TRUE(touched) << "the can never reached the box";
}

TEST_F(SimbodyContactTest, ObjectOnAnObjectGeneratesItsWeight) {
  sim::Scene s = test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.0251}));
  s.objects.push_back({"box5_light", test::make_pose({0.5, 0.0, 0.0752}, 0.3)});
  auto b = make(s);
  b->step(0.5);
  const auto& c = b->contacts();
  const double top = sim::contact_force(c, b->object_body(0), b->object_body(1));
  const double bottom = sim::contact_force(c, b->table_body(), b->object_body(0));
  EXPECT_NEAR(top, 0.1 * 9.81, 0.05 * 0.1 * 9.81);
  EXPECT_NEAR(bottom, 0.4 * 9.81, 0.05 * 0.4 * 9.81);
  EXPECT_NEAR(b->object_pose(1).translation().z(), 0.075, 0.001)
      << "the top box sinks into the bottom one";
  // The normal pushes the upper (higher handle) box up.
  for (const auto& k : c)
    if (k.a == b->object_body(0) && k.b == b->object_body(1)) {
      EXPECT_GT(k.normal.z(), 0.95);
    }
}

TEST_F(SimbodyContactTest, FingerPadsSqueezeAndHoldAnObject) {
  // A light 5 cm cube between the pads of the ready pose, the gripper open by 2 mm more than the
  // cube.
  const Pose tcp = model_->forward(model_->ready(), robot::Frame::kTcp);
  Pose T = tcp;
  const Eigen::Vector3d start = T.translation();
  auto b = make(test::one_object_scene("box5_light", T), true, 0.052);
  const sim::BodyHandle obj = b->object_body(0);
  b->command_gripper({0.0, 0.05, 20.0});
  b->step(0.3);
  for (int f = 0; f < 2; ++f) {
    const double force = sim::contact_force(b->contacts(), b->finger_body(f), obj);
    EXPECT_NEAR(force, 20.0, 3.0) << "finger " << f;
  }
  EXPECT_NEAR(b->gripper_width(), 0.05, 0.002);
  b->step(1.0);
  // Held: it neither fell nor slid more than 2 mm in the second.
  const Eigen::Vector3d p = b->object_pose(0).translation();
  EXPECT_LT((p - start).norm(), 0.005);
  const double z1 = p.z();
  b->step(1.0);
  EXPECT_NEAR(b->object_pose(0).translation().z(), z1, 0.002);
  EXPECT_TRUE(sim::in_contact(b->contacts(), b->finger_body(0), obj));
  EXPECT_TRUE(sim::in_contact(b->contacts(), b->finger_body(1), obj));
}

TEST_F(SimbodyContactTest, WithoutTheGripTheObjectFalls) {
  // The same cube with the gripper left open drops to the table: the grip above is the pads' doing.
  const Pose tcp = model_->forward(model_->ready(), robot::Frame::kTcp);
  auto b = make(test::one_object_scene("box5_light", tcp), true, 0.08);
  b->step(0.3);
  EXPECT_LT(b->object_pose(0).translation().z(), tcp.translation().z() - 0.1);
}

TEST_F(SimbodyContactTest, TableFrictionBelowTwiceTheObjectFrictionIsRequired) {
  scene_ = test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.0251}));
  sim::BackendSetup setup;
  setup.scene = &scene_;
  setup.catalog = catalog_;
  setup.physics.friction = 0.3;
  setup.physics.table_friction = 0.8;
  EXPECT_THROW(backends::make_simbody_backend(setup), ConfigError);
}

}  // namespace
}  // namespace nbvgrasp
