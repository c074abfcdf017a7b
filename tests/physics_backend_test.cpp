// The shared, engine-agnostic physics suite: every backend registered by name must pass it
// unchanged (INSTANTIATE_TEST_SUITE_P at the bottom lists the engines). Thresholds come from issue
// 7; where an engine needs a different one it must be written here with the reason.

#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "nbvgrasp/backends/register_backends.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/robot/cartesian_controller.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/grasp_executor.hpp"
#include "nbvgrasp/sim/physics_backend.hpp"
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
    const double t = time_to_rest(*b, 2.0);
    ASSERT_GT(t, 0.0) << "not at rest within 2 s";
    EXPECT_GT(lowest_z(*b, 0, id), -0.002);
  }
}

TEST_P(PhysicsBackendTest, ContactForcesOfARestingBoxBalanceItsWeight) {
  auto b = make(test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.0251})));
  if (!b->capabilities().contact_forces) GTEST_SKIP() << "engine reports no contact forces";
  b->step(0.5);
  const double f = sim::contact_force(b->contacts(), b->table_body(), b->object_body(0));
  EXPECT_NEAR(f, 0.3 * 9.81, 0.05 * 0.3 * 9.81);
  // Normals point from the table into the box.
  for (const auto& c : b->contacts()) EXPECT_GT(c.normal.z(), 0.99);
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
    ASSERT_TRUE(sim::touching(b->contacts(), b->table_body()) ==
                std::vector<sim::BodyHandle>{b->object_body(0)})
        << phase << ": the arm touched the table";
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
  EXPECT_NEAR(q[0], model_->limits().upper[0], 5e-3);
  EXPECT_NEAR(q[3], model_->limits().lower[3], 5e-3);
  EXPECT_NEAR(q[6], model_->limits().upper[6], 5e-3);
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
Pose top_down_grasp(const Eigen::Vector3d& p) {
  Pose T = Pose::Identity();
  T.linear().col(0) = Eigen::Vector3d(-1, 0, 0);
  T.linear().col(1) = Eigen::Vector3d(0, 1, 0);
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

INSTANTIATE_TEST_SUITE_P(Engines, GraspExecutionTest, ::testing::Values(std::string("ode")),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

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

INSTANTIATE_TEST_SUITE_P(Engines, PhysicsBackendTest, ::testing::Values(std::string("ode")),
                         [](const ::testing::TestParamInfo<std::string>& info) {
                           return info.param;
                         });

}  // namespace
}  // namespace nbvgrasp
