// Grasp physics checked against answers from rigid-body statics, not against another run: both
// engines must squeeze with the commanded force, hold what Coulomb friction holds and drop what it
// drops (docs/PHYSICS.md, "Grasp-physics validation"). Every case runs on every engine
// (INSTANTIATE_TEST_SUITE_P at the bottom).
//
// Conventions of the cases: friction mu = physics.friction = 1 between pads and objects; "F" is the
// gripper's force per finger (GripperCommand::max_force, execution.grasp_force); a parallel-jaw
// grasp at an object's equator holds it while 2 mu F >= m (g + a_lift), so F* = m (g + a_lift) / (2
// mu); a_lift is the executor's peak lift acceleration (cosine profile: pi^2 v^2 / (2 L)).

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

#include "nbvgrasp/backends/register_backends.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/physics/grasp_executor.hpp"
#include "nbvgrasp/physics/physics_backend.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/scene.hpp"
#include "physics_test_util.hpp"

namespace nbvgrasp {
namespace {

using sim::ArmJoints;
using sim::GraspOutcomeType;
using sim::PhysicsBackend;

constexpr double kG = 9.81;
constexpr double kSphereRadius = 0.03;
constexpr double kCylinderRadius = 0.03;
constexpr double kCylinderHeight = 0.06;

void add_solid(ObjectCatalog* catalog, const std::string& id, const TriangleMesh& mesh, double mass,
               const Eigen::Vector3d& inertia, const Eigen::Vector3d& half_extent, double volume) {
  ObjectInfo info;
  info.id = id;
  info.class_name = id;
  info.mass = mass;
  info.inertia = inertia.asDiagonal();
  info.bbox_min = -half_extent;
  info.bbox_max = half_extent;
  info.volume = volume;
  info.graspable = true;
  info.render_mesh = id + ".render.ply";
  info.collision_mesh = id + ".collision.ply";
  catalog->add(info);
  catalog->set_meshes(id, mesh, mesh);
}

void add_sphere(ObjectCatalog* catalog, const std::string& id, double r, double mass) {
  const double i = 0.4 * mass * r * r;
  add_solid(catalog, id, test::make_sphere(r), mass, Eigen::Vector3d::Constant(i),
            Eigen::Vector3d::Constant(r), 4.0 / 3.0 * M_PI * r * r * r);
}

void add_cylinder(ObjectCatalog* catalog, const std::string& id, double r, double h, double mass) {
  const double ixx = mass * (3 * r * r + h * h) / 12.0, izz = 0.5 * mass * r * r;
  add_solid(catalog, id, test::make_cylinder(r, h), mass, Eigen::Vector3d(ixx, ixx, izz),
            Eigen::Vector3d(r, r, 0.5 * h), M_PI * r * r * h);
}

// Top-down grasp frame at p (approach -z), closing along the horizontal unit vector `closing`.
Pose top_grasp(const Eigen::Vector3d& p, const Eigen::Vector3d& closing) {
  Pose T = Pose::Identity();
  const Eigen::Vector3d z(0, 0, -1);
  const Eigen::Vector3d y = closing.normalized();
  T.linear().col(0) = y.cross(z);
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = p;
  return T;
}

class GraspPhysicsTest : public ::testing::TestWithParam<std::string> {
 protected:
  static void SetUpTestSuite() {
    backends::register_builtin_backends();
    catalog_ = new ObjectCatalog(test::physics_catalog());
    add_sphere(catalog_, "sphere30", kSphereRadius, 0.3);
    add_sphere(catalog_, "sphere30_light", kSphereRadius, 0.05);
    add_cylinder(catalog_, "cylinder30", kCylinderRadius, kCylinderHeight, 0.3);
    model_ = new robot::PandaModel(robot::PandaModel::load_default());
  }
  static void TearDownTestSuite() {
    delete catalog_;
    delete model_;
    catalog_ = nullptr;
    model_ = nullptr;
  }

  static sim::GraspExecutorOptions executor_options() {
    sim::GraspExecutorOptions o;
    o.transit_height = 0.0;  // the arm starts at the pregrasp: no transit
    return o;
  }

  // Peak acceleration of the executor's lift (cosine profile over lift_height at lift_velocity).
  static double lift_acceleration(const ExecutionConfig& cfg) {
    const double v = executor_options().lift_velocity;
    return M_PI * M_PI * v * v / (2.0 * cfg.lift_height);
  }

  // Distance along the approach from the TCP to the pads' leading edge (m): 9.5 mm for the Panda.
  static double pad_edge_beyond_tcp() {
    const robot::HandGeometry& hg = model_->description().hand;
    return hg.finger_origin_z + hg.pad_center_z + 0.5 * hg.pad_size.z() - hg.tcp_offset;
  }

  ArmJoints ik(const Pose& T_tcp) const {
    const auto q = model_->solve_ik(T_tcp, robot::Frame::kTcp, model_->ready());
    if (!q) throw InputError("test: no IK solution for the start pose");
    return *q;
  }

  std::unique_ptr<PhysicsBackend> make(const sim::Scene& scene, const ArmJoints& q0,
                                       double opening) {
    scene_ = scene;
    sim::BackendSetup setup;
    setup.scene = &scene_;
    setup.catalog = catalog_;
    setup.robot = model_;
    setup.physics = PhysicsConfig();
    setup.initial_joints = q0;
    setup.initial_gripper_width = opening;
    return sim::make_backend(GetParam(), setup);
  }

  // Executes the grasp with GraspExecutor from the pregrasp (approach, close, lift, hold).
  sim::GraspOutcome execute(const sim::Scene& scene, const Pose& T_grasp, double width,
                            double force, double hold_time = 0.5) {
    ExecutionConfig cfg;
    cfg.grasp_force = force;
    cfg.hold_time = hold_time;
    const sim::GraspExecutorOptions opt = executor_options();
    const Pose pre = sim::grasp_approach_poses(T_grasp, cfg, opt).pregrasp;
    backend_ = make(scene, ik(pre), 0.08);
    const sim::GraspExecutor executor(*model_, cfg, opt);
    const sim::GraspOutcome out = executor.execute(*backend_, T_grasp, width, 0);
    std::cout << "[" << GetParam() << "] " << sim::grasp_outcome_to_json(out) << "\n";
    return out;
  }

  struct Squeeze {
    double left_force = 0.0, right_force = 0.0;  // mean normal force finger-object (N)
    double width = 0.0;                          // mean measured opening (m)
    double max_depth = 0.0;                      // deepest finger-object contact point (m)
  };

  // The hand placed at T_grasp with the fingers open to `opening`, the gripper closed with
  // `force` per finger; forces averaged over 0.2 s after 0.8 s of closing.
  Squeeze squeeze(const sim::Scene& scene, const Pose& T_grasp, double opening, double force) {
    auto b = make(scene, ik(T_grasp), opening);
    b->command_gripper({0.0, 0.05, force});
    b->step(0.8);
    Squeeze s;
    const int n = 20;
    for (int k = 0; k < n; ++k) {
      b->step(0.01);
      s.left_force += sim::contact_force(b->contacts(), b->finger_body(0), b->object_body(0)) / n;
      s.right_force += sim::contact_force(b->contacts(), b->finger_body(1), b->object_body(0)) / n;
      s.width += b->gripper_width() / n;
      for (const sim::Contact& c : b->contacts())
        if (c.a == b->object_body(0) || c.b == b->object_body(0))
          if (b->bodies()[c.a].kind == sim::BodyKind::kFinger ||
              b->bodies()[c.b].kind == sim::BodyKind::kFinger)
            s.max_depth = std::max(s.max_depth, c.depth);
    }
    std::cout << "[" << GetParam() << "] squeeze " << force << " N: left " << s.left_force
              << " N, right " << s.right_force << " N, width " << s.width * 1e3
              << " mm, deepest contact " << s.max_depth * 1e3 << " mm\n";
    return s;
  }

  static ObjectCatalog* catalog_;
  static robot::PandaModel* model_;
  sim::Scene scene_;
  std::unique_ptr<PhysicsBackend> backend_;
};

ObjectCatalog* GraspPhysicsTest::catalog_ = nullptr;
robot::PandaModel* GraspPhysicsTest::model_ = nullptr;

// ---- squeeze: a pad pressed on a resting object with force F ----

TEST_P(GraspPhysicsTest, SqueezeOfABoxGivesTheCommandedNormalForce) {
  // Box 5 cm on the table, pads at its mid-height: each pad's normal force is F; the opening is the
  // box width less the penetration of both pads. Bound: 1 mm per side at 10 N (rigid plastic would
  // be micrometres; both engines are allowed their contact compliance, no more).
  const sim::Scene scene = test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.025}));
  for (double force : {2.0, 10.0}) {
    SCOPED_TRACE(force);
    const Squeeze s = squeeze(scene, top_grasp({0.5, 0.0, 0.025}, {0, 1, 0}), 0.07, force);
    EXPECT_NEAR(s.left_force, force, 0.05 * force);
    EXPECT_NEAR(s.right_force, force, 0.05 * force);
    EXPECT_LT(0.5 * (0.05 - s.width), 1e-3);
    EXPECT_GT(s.width, 0.05 - 2e-3);
    EXPECT_LT(s.max_depth, 1e-3);
  }
}

TEST_P(GraspPhysicsTest, SqueezeOfASphereAtItsEquatorGivesTheCommandedNormalForce) {
  // The pads' faces touch the sphere at its equator (the only points whose normal is horizontal),
  // so the normal force is F there too and the opening the diameter less the penetration.
  const sim::Scene scene =
      test::one_object_scene("sphere30", test::make_pose({0.5, 0.0, kSphereRadius}));
  const Squeeze s = squeeze(scene, top_grasp({0.5, 0.0, kSphereRadius}, {0, 1, 0}), 0.08, 10.0);
  EXPECT_NEAR(s.left_force, 10.0, 0.5);
  EXPECT_NEAR(s.right_force, 10.0, 0.5);
  EXPECT_LT(0.5 * (2 * kSphereRadius - s.width), 1e-3);
  EXPECT_LT(s.max_depth, 1e-3);
}

// ---- lift at the equator: held for F >= 1.5 F*, slips for F <= 0.5 F* ----

struct LiftCase {
  const char* id;
  double mass;
  double center_z;  // object frame height when resting
};

TEST_P(GraspPhysicsTest, LiftAtTheEquatorHoldsAboveTheFrictionThresholdAndSlipsBelow) {
  const ExecutionConfig cfg;
  const double mu = PhysicsConfig().friction;
  const LiftCase cases[] = {{"box5", 0.3, 0.025},
                            {"sphere30", 0.3, kSphereRadius},
                            {"cylinder30", 0.3, 0.5 * kCylinderHeight}};
  for (const LiftCase& c : cases) {
    SCOPED_TRACE(c.id);
    const double f_star = c.mass * (kG + lift_acceleration(cfg)) / (2.0 * mu);
    const sim::Scene scene = test::one_object_scene(c.id, test::make_pose({0.5, 0.0, c.center_z}));
    const Pose T = top_grasp({0.5, 0.0, c.center_z}, {0, 1, 0});
    const double width = 0.05 + (c.id == std::string("box5") ? 0.0 : 0.01);
    const auto held = execute(scene, T, width, 1.5 * f_star);
    EXPECT_EQ(held.type, GraspOutcomeType::kSuccess) << held.message;
    EXPECT_NEAR(held.evidence.grip_force, 2 * 1.5 * f_star, 0.1 * 2 * 1.5 * f_star);
    const auto dropped = execute(scene, T, width, 0.5 * f_star);
    EXPECT_EQ(dropped.type, GraspOutcomeType::kSlipped) << dropped.message;
    EXPECT_LT(dropped.evidence.target_lift, 0.02);
  }
}

// ---- squeeze-out: a sphere gripped above its equator ----

TEST_P(GraspPhysicsTest, SphereGrippedAboveItsEquatorStaysOrIsSqueezedOutAsFrictionSays) {
  // A top grasp whose pads end above the sphere's equator touches it with the pads' leading (lower)
  // edges, at the height of that edge: contact angle theta above the equator with
  // sin(theta) = (edge height - centre height) / R. The contact normal then leans theta from the
  // closing axis; with the light sphere (gravity is 2 % of the squeeze) it stays while
  // tan(theta) < mu and is pushed out of the fingers (down, back onto the table) while
  // tan(theta) > mu. Cases at tan(theta) = 0.7 mu and 1.3 mu.
  const double mu = PhysicsConfig().friction;
  const double R = kSphereRadius;
  const sim::Scene scene = test::one_object_scene("sphere30_light", test::make_pose({0.5, 0.0, R}));
  for (const double ratio : {0.7, 1.3}) {
    SCOPED_TRACE(ratio);
    const double theta = std::atan(ratio * mu);
    const double edge_z = R + R * std::sin(theta);
    const Pose T = top_grasp({0.5, 0.0, edge_z + pad_edge_beyond_tcp()}, {0, 1, 0});
    const auto out = execute(scene, T, 2 * R * std::cos(theta), 10.0);
    if (ratio < 1.0) {
      EXPECT_EQ(out.type, GraspOutcomeType::kSuccess) << out.message;
    } else {
      EXPECT_EQ(out.type, GraspOutcomeType::kSlipped) << out.message;
      EXPECT_LT(out.evidence.target_lift, 0.02);
    }
  }
}

// ---- rest: every catalog object resting upright on the table ----

// One scene, every catalog object (and the test shapes) upright on a grid 0.35 m apart, placed
// 0.5 mm above the table; after 1 s to settle no object may move more than 1 mm in the next 10 s.
void expect_everything_rests(const std::string& engine, const ObjectCatalog& catalog) {
  sim::Scene scene;
  scene.name = "rest";
  scene.target_index = -1;
  const std::vector<std::string> ids = catalog.ids();
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const ObjectInfo& info = catalog.get(ids[k]);
    const double x = 0.35 * static_cast<double>(k % 6) - 0.9;
    const double y = 0.35 * static_cast<double>(k / 6) - 0.9;
    scene.objects.push_back({ids[k], test::make_pose({x, y, 0.0005 - info.bbox_min.z()})});
  }
  sim::BackendSetup setup;
  setup.scene = &scene;
  setup.catalog = &catalog;
  setup.physics = PhysicsConfig();
  auto b = sim::make_backend(engine, setup);
  b->step(1.0);
  std::vector<Pose> settled;
  for (int i = 0; i < b->num_objects(); ++i) settled.push_back(b->object_pose(i));
  b->step(10.0);
  double worst = 0.0;
  std::string worst_id;
  for (int i = 0; i < b->num_objects(); ++i) {
    const double drift = translation_distance(b->object_pose(i), settled[i]);
    EXPECT_LT(drift, 1e-3) << ids[i];
    if (drift > worst) {
      worst = drift;
      worst_id = ids[i];
    }
  }
  std::cout << "[" << engine << "] largest drift in 10 s: " << worst * 1e3 << " mm (" << worst_id
            << ")\n";
}

TEST_P(GraspPhysicsTest, EveryCatalogObjectRestsOnTheTableWithoutDrift) {
  if (GetParam() == "simbody")
    GTEST_SKIP() << "Simbody integrates the 30 resting meshes for 11 s in 4-13 min on 2 cores: "
                    "run DISABLED_EveryCatalogObjectRestsOnTheTableWithoutDriftFull with "
                    "--gtest_also_run_disabled_tests (docs/PHYSICS.md has its numbers)";
  expect_everything_rests(GetParam(), *catalog_);
}

// The same on every engine, Simbody included; minutes long, run by hand.
TEST_P(GraspPhysicsTest, DISABLED_EveryCatalogObjectRestsOnTheTableWithoutDriftFull) {
  expect_everything_rests(GetParam(), *catalog_);
}

// ---- the grasp a person would choose on the catalog's YCB objects ----

TEST_P(GraspPhysicsTest, YcbObjectsAreHeldByATopGraspAcrossTheirNarrowAxis) {
  // Upright on the table; top grasp through the centre of mass across the narrower horizontal axis
  // of the box (at most 7.5 cm), pads at mid-height, or as low as the palm allows (its face is 3.7
  // cm above the TCP: at most 3 cm below the top), never lower than 2 mm above the table. 10 N per
  // finger (execution.grasp_force) holds each of these with mu = 1: the heaviest, the bleach
  // bottle (1.13 kg), needs F* = 5.8 N.
  const char* ids[] = {"003_cracker_box",    "004_sugar_box",       "005_tomato_soup_can",
                       "006_mustard_bottle", "010_potted_meat_can", "013_apple",
                       "014_lemon",          "017_orange",          "021_bleach_cleanser",
                       "040_large_marker",   "055_baseball",        "056_tennis_ball",
                       "061_foam_brick"};
  const double edge = pad_edge_beyond_tcp();
  for (const char* id : ids) {
    SCOPED_TRACE(id);
    const ObjectInfo& info = catalog_->get(id);
    const Eigen::Vector3d lo = info.bbox_min, hi = info.bbox_max;
    const double z0 = 0.0005 - lo.z();  // object frame height
    const bool narrow_x = hi.x() - lo.x() <= hi.y() - lo.y();
    const double width = narrow_x ? hi.x() - lo.x() : hi.y() - lo.y();
    ASSERT_LE(width, 0.075);
    const double bottom = z0 + lo.z(), top = z0 + hi.z();
    const double tcp_z = std::max({0.5 * (bottom + top), top - 0.03, edge + 0.002});
    const sim::Scene scene = test::one_object_scene(id, test::make_pose({0.5, 0.0, z0}));
    const Pose T = top_grasp({0.5, 0.0, tcp_z},
                             narrow_x ? Eigen::Vector3d(1, 0, 0) : Eigen::Vector3d(0, 1, 0));
    const auto out = execute(scene, T, width, ExecutionConfig().grasp_force);
    EXPECT_EQ(out.type, GraspOutcomeType::kSuccess) << out.message;
    EXPECT_GT(out.evidence.target_lift, 0.09);
  }
}

INSTANTIATE_TEST_SUITE_P(Engines, GraspPhysicsTest,
                         ::testing::Values(std::string("ode"), std::string("simbody")),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

TEST(ExecutableGraspPoses, ThePoseAsGivenUnlessTheTurnedGraspIsAllowed) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.4, -0.1, 0.05);
  ExecutionConfig cfg;
  cfg.try_turned_grasp = false;
  const std::vector<Pose> as_posed = sim::executable_grasp_poses(T, cfg);
  ASSERT_EQ(as_posed.size(), 1u);
  EXPECT_TRUE(as_posed[0].isApprox(T, 0.0));
  cfg.try_turned_grasp = true;
  const std::vector<Pose> both = sim::executable_grasp_poses(T, cfg);
  ASSERT_EQ(both.size(), 2u);
  EXPECT_TRUE(both[0].isApprox(T, 0.0));
  // Turned by pi about the approach: same position and approach, x and y reversed.
  EXPECT_TRUE(both[1].translation().isApprox(T.translation(), 1e-15));
  EXPECT_TRUE(both[1].linear().col(2).isApprox(T.linear().col(2), 1e-12));
  EXPECT_TRUE(both[1].linear().col(0).isApprox(-T.linear().col(0), 1e-12));
  EXPECT_TRUE(both[1].linear().col(1).isApprox(-T.linear().col(1), 1e-12));
}

}  // namespace
}  // namespace nbvgrasp
