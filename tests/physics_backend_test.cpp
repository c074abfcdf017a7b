// The shared, engine-agnostic physics suite: every backend registered by name must pass it
// unchanged (INSTANTIATE_TEST_SUITE_P at the bottom lists the engines). Thresholds are the same for
// every engine; where an engine needs a different one it must be written here with the reason.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "nbvgrasp/backends/register_backends.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/physics/grasp_executor.hpp"
#include "nbvgrasp/physics/physics_backend.hpp"
#include "nbvgrasp/physics/scene_generator.hpp"
#include "nbvgrasp/robot/cartesian_controller.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/scene.hpp"
#include "physics_test_util.hpp"

namespace nbvgrasp {
namespace {

using sim::ArmJoints;
using sim::PhysicsBackend;

class PhysicsBackendTest : public ::testing::TestWithParam<std::string> {
 protected:
  static void SetUpTestSuite() {
    backends::register_builtin_backends();
    catalog_ = new ObjectCatalog(test::physics_catalog());
    model_ = new robot::PandaModel(robot::PandaModel::load_default());
  }
  static void TearDownTestSuite() {
    delete catalog_;
    delete model_;
    catalog_ = nullptr;
    model_ = nullptr;
  }

  std::unique_ptr<PhysicsBackend> make(const sim::Scene& scene, bool with_robot = false,
                                       const ArmJoints* q0 = nullptr) {
    scene_ = scene;
    sim::BackendSetup setup;
    setup.scene = &scene_;
    setup.catalog = catalog_;
    setup.robot = with_robot ? model_ : nullptr;
    setup.physics = PhysicsConfig();
    setup.initial_joints = q0 ? *q0 : model_->ready();
    return sim::make_backend(GetParam(), setup);
  }

  // Lowest point of object i's collision mesh in the world (m).
  double lowest_z(const PhysicsBackend& b, int i, const std::string& id) const {
    const Pose T = b.object_pose(i);
    double z = 1e9;
    for (const auto& v : catalog_->collision_mesh(id).vertices) z = std::min(z, (T * v).z());
    return z;
  }

  static ObjectCatalog* catalog_;
  static robot::PandaModel* model_;
  sim::Scene scene_;
};

ObjectCatalog* PhysicsBackendTest::catalog_ = nullptr;
robot::PandaModel* PhysicsBackendTest::model_ = nullptr;

// Steps until every object is at rest (speed < 1 mm/s, angular speed < 0.01 rad/s) or `max_time`
// passes; returns the time it took, or a negative value.
double time_to_rest(PhysicsBackend& b, double max_time) {
  const double t0 = b.time();
  while (b.time() - t0 < max_time) {
    b.step(0.01);
    bool rest = true;
    for (int i = 0; i < b.num_objects(); ++i) {
      const auto h = b.object_body(i);
      rest = rest && b.body_linear_velocity(h).norm() < 1e-3 &&
             b.body_angular_velocity(h).norm() < 1e-2;
    }
    if (rest) return b.time() - t0;
  }
  return -1.0;
}

TEST_P(PhysicsBackendTest, DroppedBoxComesToRestOnTheTable) {
  Pose T = test::make_pose({0.5, 0.0, 0.08}, 0.3);
  T.linear() = T.linear() * Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX()).toRotationMatrix();
  auto b = make(test::one_object_scene("box5", T));
  const double t = time_to_rest(*b, 2.0);
  ASSERT_GT(t, 0.0) << "not at rest within 2 s";
  EXPECT_GT(lowest_z(*b, 0, "box5"), -0.002);
  EXPECT_LT(lowest_z(*b, 0, "box5"), 0.002);
  // It lies flat on a face: its centre is half a side above the table.
  EXPECT_NEAR(b->object_pose(0).translation().z(), 0.025, 0.002);
}

TEST_P(PhysicsBackendTest, DroppedYcbObjectComesToRestOnTheTable) {
  for (const std::string id : {"005_tomato_soup_can", "006_mustard_bottle", "011_banana"}) {
    SCOPED_TRACE(id);
    const ObjectInfo& info = catalog_->get(id);
    Pose T = test::make_pose({0.5, 0.0, 0.03 - info.bbox_min.z()}, 0.7);
    T.linear() = T.linear() * Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).toRotationMatrix();
    auto b = make(test::one_object_scene(id, T));
    // Simbody: 3 s. The mustard bottle, dropped tilted, rocks on its rim; Simbody's compliant
    // contact only loses that energy through Hunt-Crossley damping and the rolling resistance, and
    // it rests after about 2.6 s (ODE's velocity-level contacts, inelastic by construction: 1.5 s);
    // both end within 1 mm of the same pose (docs/ENGINES.md).
    const double max_time = GetParam() == "simbody" ? 3.0 : 2.0;
    const double t = time_to_rest(*b, max_time);
    ASSERT_GT(t, 0.0) << "not at rest within " << max_time << " s";
    EXPECT_GT(lowest_z(*b, 0, id), -0.002);
  }
}

TEST_P(PhysicsBackendTest, ContactForcesOfARestingBoxBalanceItsWeight) {
  auto b = make(test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.0251})));
  if (!b->capabilities().contact_forces) GTEST_SKIP() << "engine reports no contact forces";
  b->step(0.5);
  // A sleeping box lists no table contact (contacts() doc): one awake step lists them again.
  b->wake_objects();
  b->step(0.002);  // one step
  const double f = sim::contact_force(b->contacts(), b->table_body(), b->object_body(0));
  EXPECT_NEAR(f, 0.3 * 9.81, 0.05 * 0.3 * 9.81);
  // Normals point from the table into the box.
  for (const auto& c : b->contacts()) EXPECT_GT(c.normal.z(), 0.99);
}

TEST_P(PhysicsBackendTest, RestingObjectSleepsAndStaysPut) {
  auto b = make(test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.0251})));
  if (!b->capabilities().sleeping) GTEST_SKIP() << "engine has no sleeping bodies";
  b->step(0.5);
  const Pose asleep = b->object_pose(0);
  // Asleep: neither simulated nor in contact with anything listed.
  EXPECT_TRUE(sim::touching(b->contacts(), b->object_body(0)).empty());
  b->step(1.0);
  EXPECT_EQ(b->object_pose(0).matrix(), asleep.matrix());
  // Awake again, it still rests where it slept.
  b->wake_objects();
  b->step(0.2);
  EXPECT_LT(translation_distance(b->object_pose(0), asleep), 1e-4);
  EXPECT_FALSE(sim::touching(b->contacts(), b->object_body(0)).empty());
}

TEST_P(PhysicsBackendTest, PushingASleepingObjectWakesIt) {
  auto b = make(test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.0251})));
  b->step(0.5);
  const double x0 = b->object_pose(0).translation().x();
  for (int k = 0; k < 20; ++k) {
    b->apply_object_wrench(0, Eigen::Vector3d(10.0, 0.0, 0.0), Eigen::Vector3d::Zero());
    b->step(0.01);
  }
  EXPECT_GT(b->object_pose(0).translation().x() - x0, 0.01);
}

TEST_P(PhysicsBackendTest, AnAwakeObjectWakesTheSleepingOneItHits) {
  sim::Scene scene = test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.0251}));
  scene.objects.push_back({"box5", test::make_pose({0.5, 0.3, 0.0251})});
  auto b = make(scene);
  if (!b->capabilities().sleeping) GTEST_SKIP() << "engine has no sleeping bodies";
  b->step(0.5);
  const Pose a0 = b->object_pose(0);
  // The second box, moved (and so woken) against the first one's side with 5 mm overlap: the
  // contact must push the sleeping box too.
  b->set_object_pose(1, test::make_pose({0.545, 0.0, 0.0251}));
  b->step(0.3);
  EXPECT_LT(b->object_pose(0).translation().x(), a0.translation().x() - 1e-3);
  EXPECT_GT(b->object_pose(1).translation().x(), 0.545 + 1e-3);
}

TEST_P(PhysicsBackendTest, SleepingCanBeSwitchedOff) {
  PhysicsConfig physics;
  physics.sleep_speed = 0.0;
  scene_ = test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.0251}));
  sim::BackendSetup setup;
  setup.scene = &scene_;
  setup.catalog = catalog_;
  setup.physics = physics;
  auto b = sim::make_backend(GetParam(), setup);
  EXPECT_FALSE(b->capabilities().sleeping);
  b->step(1.0);
  EXPECT_FALSE(sim::touching(b->contacts(), b->object_body(0)).empty());
}

TEST_P(PhysicsBackendTest, RobotLinkFramesMatchForwardKinematics) {
  const ArmJoints q = model_->ready();
  auto b = make(test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.025})), true, &q);
  const auto frames = model_->link_poses(q);
  for (int i = 1; i <= 7; ++i) {
    const Pose T = b->body_pose(b->link_body(i));
    EXPECT_LT(translation_distance(T, frames[i - 1]), 1e-9) << "link " << i;
    EXPECT_LT(rotation_distance(T, frames[i - 1]), 1e-9) << "link " << i;
  }
  const Pose hand = model_->forward(q, robot::Frame::kHand);
  EXPECT_LT(translation_distance(b->hand_pose(), hand), 1e-9);
  EXPECT_LT((b->joint_positions() - q).norm(), 1e-9);
  EXPECT_NEAR(b->gripper_width(), 0.08, 1e-9);
}

TEST_P(PhysicsBackendTest, PositionCommandHoldsAndReachesConfigurations) {
  const ArmJoints q0 = model_->ready();
  auto b = make(test::one_object_scene("box5", test::make_pose({0.5, 0.2, 0.025})), true, &q0);
  b->step(0.5);
  EXPECT_LT((b->joint_positions() - q0).cwiseAbs().maxCoeff(), 1e-4);
  ArmJoints q1 = q0;
  q1[0] += 0.3;
  q1[3] += 0.2;
  q1[5] -= 0.2;
  b->command_joint_positions(q1);
  b->step(1.0);
  EXPECT_LT((b->joint_positions() - q1).cwiseAbs().maxCoeff(), 1e-3);
  // The engine's link frames follow its own joint readings.
  const auto frames = model_->link_poses(b->joint_positions());
  EXPECT_LT(
      translation_distance(b->hand_pose(), frames[7] * model_->flange_to(robot::Frame::kHand)),
      1e-4);
}

TEST_P(PhysicsBackendTest, GripperOpensAndClosesToTheCommandedWidth) {
  const ArmJoints q0 = model_->ready();
  auto b = make(test::one_object_scene("box5", test::make_pose({0.5, 0.2, 0.025})), true, &q0);
  b->command_gripper({0.03, 0.05, 20.0});
  b->step(1.0);
  EXPECT_NEAR(b->gripper_width(), 0.03, 5e-4);
  b->command_gripper({0.07, 0.05, 20.0});
  b->step(1.0);
  EXPECT_NEAR(b->gripper_width(), 0.07, 5e-4);
  // Symmetric: the TCP stays midway between the fingers.
  const Pose l = b->body_pose(b->finger_body(0));
  const Pose r = b->body_pose(b->finger_body(1));
  const Pose tcp = b->hand_pose() * Eigen::Translation3d(0, 0, 0.1034);
  EXPECT_LT((0.5 * (l.translation() + r.translation()) - tcp.translation()).head<2>().norm(), 0.05);
}

TEST_P(PhysicsBackendTest, ArmFollowsACartesianCommandWithinTwoMillimetres) {
  const ArmJoints q0 = model_->ready();
  auto b = make(test::one_object_scene("box5", test::make_pose({0.5, 0.25, 0.025})), true, &q0);
  // Speed cap above the commanded 5 cm/s, so that the feedback term can correct on top of the
  // feed-forward.
  robot::CartesianControllerOptions co;
  co.max_linear_speed = 0.1;
  const robot::CartesianVelocityController ctrl(*model_, robot::Frame::kTcp, co);
  const Pose start = model_->forward(q0, robot::Frame::kTcp);
  const Eigen::Vector3d dir = Eigen::Vector3d(1.0, 0.5, -0.5).normalized();
  const double speed = 0.05, duration = 3.0, dt = 0.01;
  const Pose T_hand_tcp =
      model_->flange_to(robot::Frame::kHand).inverse() * model_->flange_to(robot::Frame::kTcp);
  double max_error = 0.0;
  for (double t = dt; t <= duration + 1e-9; t += dt) {
    Pose ref = start;
    ref.translation() += dir * speed * t;
    robot::Twist ff = robot::Twist::Zero();
    ff.head<3>() = dir * speed;
    b->command_joint_velocities(ctrl.joint_velocities(b->joint_positions(), ref, dt, ff));
    b->step(dt);
    const Pose tcp = b->hand_pose() * T_hand_tcp;
    max_error = std::max(max_error, translation_distance(tcp, ref));
    ASSERT_TRUE(model_->within_limits(b->joint_positions(), 1e-6));
  }
  EXPECT_LT(max_error, 0.002);
  // It really moved 15 cm.
  EXPECT_NEAR(translation_distance(b->hand_pose() * T_hand_tcp, start), speed * duration, 0.002);
}

TEST_P(PhysicsBackendTest, JointLimitsAreNeverExceeded) {
  // Arm pointing up, so that driving joints into their limits cannot push the hand into the table.
  ArmJoints q0;
  q0 << 0.0, 0.0, 0.0, -0.3, 0.0, 0.3, 0.0;
  auto b = make(test::one_object_scene("box5", test::make_pose({0.5, 0.25, 0.025})), true, &q0);
  ArmJoints dq;
  dq << 2.0, 0.0, 2.0, -2.0, 2.0, 2.0, 2.0;
  auto check = [&](const char* phase) {
    // Only robot bodies matter here (Simbody's compliant contact lets the resting box lose contact
    // for a step now and then, micrometres above the table, while the arm swings).
    for (sim::BodyHandle h : sim::touching(b->contacts(), b->table_body()))
      ASSERT_EQ(h, b->object_body(0))
          << phase << ": " << b->bodies()[h].name << " touched the table";
    ASSERT_TRUE(model_->within_limits(b->joint_positions(), 1e-3))
        << phase << ": t = " << b->time() << " q = " << b->joint_positions().transpose();
  };
  b->command_joint_velocities(dq);
  for (int k = 0; k < 300; ++k) {
    b->step(0.01);
    check("velocity command");
  }
  // Every commanded joint ends at its limit.
  const ArmJoints q = b->joint_positions();
  // Within 1 cm-rad: a velocity motor pushing into ODE's joint stop chatters by a few mrad.
  EXPECT_NEAR(q[0], model_->limits().upper[0], 1e-2);
  EXPECT_NEAR(q[3], model_->limits().lower[3], 1e-2);
  EXPECT_NEAR(q[6], model_->limits().upper[6], 1e-2);
  ArmJoints beyond = q0;
  beyond[0] = model_->limits().lower[0] - 1.0;
  beyond[3] = model_->limits().upper[3] + 1.0;
  beyond[6] = model_->limits().lower[6] - 1.0;
  b->command_joint_positions(beyond);
  for (int k = 0; k < 400; ++k) {
    b->step(0.01);
    check("position command");
  }
  EXPECT_NEAR(b->joint_positions()[0], model_->limits().lower[0], 5e-3);
}

TEST_P(PhysicsBackendTest, BlowUpIsReportedAsPhysicsError) {
  auto b = make(test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.025})));
  b->step(0.01);
  EXPECT_TRUE(b->healthy());
  b->set_object_pose(0, test::make_pose({50.0, 0.0, 0.5}));
  EXPECT_THROW(b->step(0.01), PhysicsError);
  EXPECT_FALSE(b->healthy());
  EXPECT_NE(b->health_message().find("box5"), std::string::npos) << b->health_message();
  EXPECT_THROW(b->step(0.01), PhysicsError);
}

TEST_P(PhysicsBackendTest, AbsurdForceIsABlowUpReportedAsPhysicsError) {
  // Fault injection (docs/RELIABILITY.md): 1e6 N on a 0.3 kg box accelerates it past the 20 m/s
  // speed bound within the first internal step; the engine must notice and stop, naming the body.
  auto b = make(test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.025})));
  b->step(0.02);
  b->apply_object_wrench(0, Eigen::Vector3d(0.0, 1e6, 1e6), Eigen::Vector3d::Zero());
  EXPECT_THROW(b->step(0.01), PhysicsError);
  EXPECT_FALSE(b->healthy());
  EXPECT_NE(b->health_message().find("box5"), std::string::npos) << b->health_message();
  EXPECT_THROW(b->step(0.01), PhysicsError);
}

TEST_P(PhysicsBackendTest, NanStateIsReportedAsPhysicsError) {
  sim::Scene s = test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.025}));
  s.objects.push_back({"box5_light", test::make_pose({0.5, 0.2, 0.025})});
  auto b = make(s);
  b->step(0.02);
  b->inject_nan_velocity(1);
  EXPECT_THROW(b->step(0.01), PhysicsError);
  EXPECT_FALSE(b->healthy());
  EXPECT_FALSE(b->health_message().empty());
  EXPECT_THROW(b->step(0.01), PhysicsError);
}

TEST_P(PhysicsBackendTest, ExternalForceAcceleratesAnObjectAsNewtonSays) {
  // A free box above the table, pushed sideways with 0.6 N for 0.1 s: a = F / m = 2 m/s^2 (gravity
  // acts along z only), so v_y = 0.2 m/s; the wrench lasts for that step() call only.
  auto b = make(test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.5})));
  b->apply_object_wrench(0, Eigen::Vector3d(0.0, 0.6, 0.0), Eigen::Vector3d::Zero());
  b->step(0.1);
  EXPECT_NEAR(b->body_linear_velocity(b->object_body(0)).y(), 0.2, 0.002);
  b->step(0.1);
  EXPECT_NEAR(b->body_linear_velocity(b->object_body(0)).y(), 0.2, 0.002) << "the force stopped";
  EXPECT_THROW(b->apply_object_wrench(0, Eigen::Vector3d(NAN, 0, 0), Eigen::Vector3d::Zero()),
               InputError);
  EXPECT_THROW(b->apply_object_wrench(5, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()),
               InputError);
}

TEST_P(PhysicsBackendTest, UnknownObjectIdIsAClearError) {
  sim::Scene s = test::one_object_scene("no_such_object", test::make_pose({0.5, 0.0, 0.025}));
  try {
    make(s);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_object"), std::string::npos) << e.what();
  }
}

TEST_P(PhysicsBackendTest, ObjectInsideTheTableIsAClearError) {
  sim::Scene s = test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.0}));
  try {
    make(s);
    FAIL() << "expected an error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("objects[0]"), std::string::npos) << e.what();
  }
}

TEST_P(PhysicsBackendTest, InitialConfigurationOutsideTheLimitsIsAClearError) {
  ArmJoints q = model_->ready();
  q[3] = 0.5;  // joint 4 must stay negative
  EXPECT_THROW(make(test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.025})), true, &q),
               InputError);
}

TEST_P(PhysicsBackendTest, SameInputsGiveIdenticalTrajectories) {
  Pose T = test::make_pose({0.5, 0.0, 0.1}, 0.2);
  T.linear() = T.linear() * Eigen::AngleAxisd(0.9, Eigen::Vector3d::UnitX()).toRotationMatrix();
  sim::Scene s = test::one_object_scene("006_mustard_bottle", T);
  s.objects.push_back({"box5", test::make_pose({0.52, 0.05, 0.1})});
  Pose p[2];
  for (int run = 0; run < 2; ++run) {
    auto b = make(s);
    b->step(1.0);
    p[run] = b->object_pose(0);
  }
  EXPECT_EQ(p[0].matrix(), p[1].matrix());
}

// ---- grasp execution (GraspExecutor on each engine) ----

// Top-down grasp at `p`: approach straight down, fingers closing along world y.
// Camera (hand +x) facing away from the robot, as the hand hangs in the ready configuration: the
// executor drives the pose as given (ExecutionConfig::try_turned_grasp is off).
Pose top_down_grasp(const Eigen::Vector3d& p) {
  Pose T = Pose::Identity();
  T.linear().col(0) = Eigen::Vector3d(1, 0, 0);
  T.linear().col(1) = Eigen::Vector3d(0, -1, 0);
  T.linear().col(2) = Eigen::Vector3d(0, 0, -1);
  T.translation() = p;
  return T;
}

class GraspExecutionTest : public PhysicsBackendTest {
 protected:
  sim::GraspOutcome grasp(const sim::Scene& scene, const Pose& T_grasp, double width, int target,
                          ExecutionConfig cfg = ExecutionConfig()) {
    const ArmJoints q0 = model_->ready();
    backend_ = make(scene, true, &q0);
    const sim::GraspExecutor executor(*model_, cfg);
    return executor.execute(*backend_, T_grasp, width, target);
  }
  static sim::Scene box_scene() {
    return test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.025}));
  }
  std::unique_ptr<PhysicsBackend> backend_;
};

TEST_P(GraspExecutionTest, TopDownGraspOfABoxLiftsItAndHoldsItWithoutSlip) {
  ExecutionConfig cfg;
  cfg.hold_time = 2.0;
  const auto out = grasp(box_scene(), top_down_grasp({0.5, 0.0, 0.025}), 0.05, 0, cfg);
  ASSERT_EQ(out.type, sim::GraspOutcomeType::kSuccess) << sim::grasp_outcome_to_json(out);
  std::cout << sim::grasp_outcome_to_json(out) << "\n";
  EXPECT_NEAR(out.evidence.target_lift, cfg.lift_height, 0.01);
  EXPECT_LT(out.evidence.slip, 0.005);
  EXPECT_NEAR(out.evidence.final_width, 0.05, 0.003);
  EXPECT_TRUE(out.evidence.target_left_contact && out.evidence.target_right_contact);
  EXPECT_GT(out.evidence.grip_force, 0.5 * 2 * cfg.grasp_force);
}

TEST_P(GraspExecutionTest, WeakGripOfOneNewtonSlips) {
  ExecutionConfig cfg;
  cfg.grasp_force = 1.0;  // 2 x 1 N x mu 1 < 0.3 kg x 9.81 m/s^2
  const auto out = grasp(box_scene(), top_down_grasp({0.5, 0.0, 0.025}), 0.05, 0, cfg);
  EXPECT_EQ(out.type, sim::GraspOutcomeType::kSlipped) << sim::grasp_outcome_to_json(out);
  EXPECT_LT(out.evidence.target_lift, cfg.success_height);
}

TEST_P(GraspExecutionTest, GraspShiftedSixCentimetresSidewaysMisses) {
  const auto out = grasp(box_scene(), top_down_grasp({0.44, 0.0, 0.025}), 0.05, 0);
  EXPECT_EQ(out.type, sim::GraspOutcomeType::kMissed) << sim::grasp_outcome_to_json(out);
  EXPECT_TRUE(out.evidence.held_after_close.empty());
  EXPECT_LT(out.evidence.width_after_close, 0.005);
}

TEST_P(GraspExecutionTest, GraspShiftedAlongTheClosingDirectionIsBlockedByTheBox) {
  // One finger lands on the top face of the box.
  const auto out = grasp(box_scene(), top_down_grasp({0.5, 0.06, 0.025}), 0.05, 0);
  EXPECT_EQ(out.type, sim::GraspOutcomeType::kCollision) << sim::grasp_outcome_to_json(out);
  EXPECT_NE(out.evidence.collision.find("box5"), std::string::npos) << out.evidence.collision;
}

TEST_P(GraspExecutionTest, GraspingTheNeighbourIsWrongObject) {
  sim::Scene s = test::one_object_scene("box5", test::make_pose({0.5, -0.06, 0.025}));
  s.objects.push_back({"box5_light", test::make_pose({0.5, 0.06, 0.025})});
  const auto out = grasp(s, top_down_grasp({0.5, 0.06, 0.025}), 0.05, 0);
  EXPECT_EQ(out.type, sim::GraspOutcomeType::kWrongObject) << sim::grasp_outcome_to_json(out);
  EXPECT_EQ(out.evidence.held_after_close, std::vector<std::string>{"box5_light"});
}

TEST_P(GraspExecutionTest, GraspOutOfReachIsUnreachable) {
  sim::Scene s = box_scene();
  const auto out = grasp(s, top_down_grasp({1.4, 0.0, 0.025}), 0.05, 0);
  EXPECT_EQ(out.type, sim::GraspOutcomeType::kUnreachable) << sim::grasp_outcome_to_json(out);
}

TEST_P(GraspExecutionTest, SameInputsGiveTheSameOutcome) {
  const std::string a =
      sim::grasp_outcome_to_json(grasp(box_scene(), top_down_grasp({0.5, 0.0, 0.025}), 0.05, 0));
  const Pose final_a = backend_->object_pose(0);
  const std::string b =
      sim::grasp_outcome_to_json(grasp(box_scene(), top_down_grasp({0.5, 0.0, 0.025}), 0.05, 0));
  EXPECT_EQ(a, b);
  EXPECT_EQ(final_a.matrix(), backend_->object_pose(0).matrix());
}

INSTANTIATE_TEST_SUITE_P(Engines, GraspExecutionTest,
                         ::testing::Values(std::string("ode"), std::string("simbody")),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

// ---- scene generation (settled by each engine) ----

class SceneGenerationTest : public PhysicsBackendTest {
 protected:
  sim::GeneratedScene generate(const std::string& kind, std::uint64_t seed) {
    sim::SceneGeneratorOptions o;
    o.kind = kind;
    o.backend = GetParam();
    const sim::SceneGenerator generator(*catalog_, Config(), o);
    return generator.generate(seed);
  }
  void expect_valid(const sim::GeneratedScene& g) {
    const sim::Scene& s = g.scene;
    ASSERT_GE(s.objects.size(), 4u);
    ASSERT_LE(s.objects.size(), 8u);
    ASSERT_GE(s.target_index, 0);
    EXPECT_TRUE(catalog_->get(s.objects[s.target_index].id).graspable);
    EXPECT_EQ(s.target_class, catalog_->get(s.objects[s.target_index].id).class_name);
    EXPECT_GE(s.occlusion, 0.7);
    const WorkspaceConfig w;
    for (const auto& o : s.objects) {
      const Eigen::Vector3d p = o.T_world_object.translation();
      EXPECT_TRUE(p.x() >= w.origin.x() && p.x() <= w.origin.x() + w.size &&
                  p.y() >= w.origin.y() && p.y() <= w.origin.y() + w.size)
          << o.id << " at " << p.transpose();
    }
    // The measured occlusion is reproducible from the file's poses.
    EXPECT_DOUBLE_EQ(
        sim::initial_view_occlusion(s, *catalog_, Config(), s.target_index, 1000, s.seed),
        s.occlusion);
    // Settled: loaded again, nothing moves by more than 2 mm in 0.5 s.
    auto b = make(s);
    b->step(0.5);
    for (int i = 0; i < b->num_objects(); ++i)
      EXPECT_LT(translation_distance(b->object_pose(i), s.objects[i].T_world_object), 0.002)
          << s.objects[i].id;
  }
};

TEST_P(SceneGenerationTest, PackedSceneIsSettledAndItsTargetOccluded) {
  const auto g = generate("packed", 7);
  expect_valid(g);
  // Packed objects start upright: most stay upright (z axis within 30 degrees of vertical).
  int upright = 0;
  for (const auto& o : g.scene.objects)
    upright += o.T_world_object.linear()(2, 2) > std::cos(M_PI / 6);
  EXPECT_GE(upright, static_cast<int>(g.scene.objects.size()) / 2);
}

TEST_P(SceneGenerationTest, PileSceneIsSettledAndItsTargetOccluded) {
  expect_valid(generate("pile", 3));
}

TEST_P(SceneGenerationTest, SameSeedGivesTheIdenticalScene) {
  const auto a = generate("packed", 11);
  const auto b = generate("packed", 11);
  EXPECT_EQ(sim::scene_to_json(a.scene), sim::scene_to_json(b.scene));
  EXPECT_EQ(a.attempts, b.attempts);
  const auto c = generate("packed", 12);
  EXPECT_NE(sim::scene_to_json(a.scene), sim::scene_to_json(c.scene));
}

// ODE only: experiments always settle their scenes with ODE (SceneGeneratorOptions::backend) so
// both engines run the same saved scenes; settling piles with Simbody takes minutes per scene on 2
// cores, far beyond the test budget. Simbody's settling itself is covered by the resting-object
// tests above.
INSTANTIATE_TEST_SUITE_P(Engines, SceneGenerationTest, ::testing::Values(std::string("ode")),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

TEST(SceneOcclusion, CubeAloneMatchesTheHandCountOfVisibleFaces) {
  // A cube on the table below the initial camera (azimuth 180 deg, elevation 40 deg, at y = 0):
  // only its top and its -x face are visible, 2 of 6 equal faces, so 4/6 of the surface is
  // occluded.
  ObjectCatalog catalog = test::physics_catalog();
  const Config config;
  const Eigen::Vector3d c = config.workspace.center();
  sim::Scene s = test::one_object_scene("box5", test::make_pose({c.x(), 0.0, 0.025}));
  const double occ = sim::initial_view_occlusion(s, catalog, config, 0, 4000, 1);
  EXPECT_NEAR(occ, 4.0 / 6.0, 0.02);
  // A tall box between the camera and the cube hides it completely.
  test::add_box(&catalog, "wall", Eigen::Vector3d(0.02, 0.2, 0.2), 0.5);
  s.objects.push_back({"wall", test::make_pose({c.x() - 0.06, 0.0, 0.1})});
  EXPECT_DOUBLE_EQ(sim::initial_view_occlusion(s, catalog, config, 0, 1000, 1), 1.0);
}

TEST(SceneGeneratorOptions, BadOptionsAreClearErrors) {
  ObjectCatalog catalog = test::physics_catalog();
  sim::SceneGeneratorOptions o;
  o.kind = "heap";
  EXPECT_THROW(sim::SceneGenerator(catalog, Config(), o), InputError);
  o.kind = "packed";
  o.object_ids = {"no_such_object"};
  EXPECT_THROW(sim::SceneGenerator(catalog, Config(), o), NotFoundError);
  o.object_ids.clear();
  o.min_objects = 5;
  o.max_objects = 4;
  EXPECT_THROW(sim::SceneGenerator(catalog, Config(), o), InputError);
}

TEST(PhysicsRegistry, UnknownBackendListsTheKnownOnes) {
  backends::register_builtin_backends();
  ObjectCatalog catalog = test::physics_catalog();
  sim::Scene s = test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.025}));
  sim::BackendSetup setup;
  setup.scene = &s;
  setup.catalog = &catalog;
  try {
    sim::make_backend("bullet", setup);
    FAIL() << "expected NotFoundError";
  } catch (const NotFoundError& e) {
    EXPECT_NE(std::string(e.what()).find("bullet"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("ode"), std::string::npos) << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(Engines, PhysicsBackendTest,
                         ::testing::Values(std::string("ode"), std::string("simbody")),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

}  // namespace
}  // namespace nbvgrasp
