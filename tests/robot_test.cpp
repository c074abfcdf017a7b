#include <cmath>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "nbvgrasp/core/camera.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/rng.hpp"
#include "nbvgrasp/robot/cartesian_controller.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/robot/robot_description.hpp"

namespace nbvgrasp::robot {
namespace {

const PandaModel& panda() {
  static const PandaModel model = PandaModel::load_default();
  return model;
}

std::string temp_path(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / "nbvgrasp_robot_test";
  std::filesystem::create_directories(dir);
  return (dir / name).string();
}

// Writes data/robots/panda.yaml with one line replaced, for the failure paths of the loader.
std::string yaml_with(const std::string& from, const std::string& to, const std::string& name) {
  std::ifstream in(default_robot_description_path());
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  text.replace(pos, from.size(), to);
  const std::string path = temp_path(name);
  std::ofstream(path) << text;
  return path;
}

void expect_input_error_mentions(const std::string& path, const std::string& field) {
  try {
    load_robot_description(path);
    FAIL() << "no error for " << field;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

// --- description ------------------------------------------------------------------------------

TEST(RobotDescription, LoadsTheReferenceTables) {
  const RobotDescription& d = panda().description();
  EXPECT_DOUBLE_EQ(d.dh[0].d, 0.333);
  EXPECT_DOUBLE_EQ(d.dh[4].a, -0.0825);
  EXPECT_DOUBLE_EQ(d.dh[7].d, 0.107);
  EXPECT_DOUBLE_EQ(d.limits.lower[3], -3.0718);
  EXPECT_DOUBLE_EQ(d.limits.upper[5], 3.7525);
  EXPECT_DOUBLE_EQ(d.limits.velocity[6], 2.61);
  EXPECT_DOUBLE_EQ(d.limits.torque[4], 12.0);
  EXPECT_DOUBLE_EQ(d.hand.tcp_offset, 0.1034);
  EXPECT_DOUBLE_EQ(d.inertial("link4").mass, 3.587895);
  EXPECT_DOUBLE_EQ(d.inertial("link1").inertia(1, 2), 0.019169);
  EXPECT_DOUBLE_EQ(d.inertial("link1").inertia(2, 1), 0.019169);
  EXPECT_EQ(d.inertials.size(), 9u);
  EXPECT_TRUE(panda().within_limits(d.ready));
  EXPECT_TRUE(panda().within_limits(d.active_grasp));
  EXPECT_THROW(d.inertial("link9"), NotFoundError);
}

TEST(RobotDescription, HandFrameIsFlangeRotatedMinus45DegreesAboutZ) {
  const Pose& T = panda().description().T_flange_hand;
  const Eigen::Matrix3d expected =
      Eigen::AngleAxisd(-M_PI / 4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_LT((T.linear() - expected).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT(T.translation().norm(), 1e-12);
}

TEST(RobotDescription, LinkRadiusIsTheLargestCapsuleOfTheLink) {
  const RobotDescription& d = panda().description();
  EXPECT_DOUBLE_EQ(d.link_radius("link5"), 0.06);  // two capsules: 0.06 and 0.025
  EXPECT_DOUBLE_EQ(d.link_radius("link6"), 0.05);
  EXPECT_DOUBLE_EQ(d.link_radius("link7"), 0.04);
  EXPECT_DOUBLE_EQ(d.link_radius("no_such_link"), 0.0);
}

TEST(RobotDescription, MissingFileIsAnInputError) {
  EXPECT_THROW(load_robot_description("/nonexistent/panda.yaml"), InputError);
}

TEST(RobotDescription, WrongFieldsNameTheField) {
  expect_input_error_mentions(
      yaml_with("  - [ 0.088,   0.0,    1.5707963267948966 ]  # joint 7\n", "", "rows.yaml"), "dh");
  expect_input_error_mentions(
      yaml_with("  lower:    [-2.8973, -1.7628,", "  lower:    [-2.8973, 1.7629,", "lim.yaml"),
      "joint_limits");
  expect_input_error_mentions(yaml_with("mass: 3.587895", "mass: -1.0", "mass.yaml"),
                              "inertials.link4.mass");
  expect_input_error_mentions(yaml_with("tcp_offset: 0.1034", "tcp_offset: abc", "tcp.yaml"),
                              "hand.tcp_offset");
  expect_input_error_mentions(yaml_with("hand_to_camera_xyz: [0.05, 0.0, 0.06]",
                                        "hand_to_camera_xyz: [0.05, 0.0]", "cam.yaml"),
                              "camera.hand_to_camera_xyz");
}

// --- forward kinematics ---------------------------------------------------------------------

TEST(PandaForwardKinematics, ZeroConfigurationMatchesReference) {
  const Joints q = Joints::Zero();
  const Pose flange = panda().forward(q, Frame::kFlange);
  EXPECT_LT((flange.translation() - Eigen::Vector3d(0.0880, 0.0, 0.9260)).norm(), 1e-4);
  EXPECT_LT((flange.linear() - Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix())
                .cwiseAbs()
                .maxCoeff(),
            1e-9);
  EXPECT_LT(
      (panda().forward(q, Frame::kTcp).translation() - Eigen::Vector3d(0.0880, 0.0, 0.8226)).norm(),
      1e-4);
}

TEST(PandaForwardKinematics, ReadyLikeConfigurationMatchesReference) {
  Joints q;
  q << 0, -M_PI / 4, 0, -3 * M_PI / 4, 0, M_PI / 2, M_PI / 4;
  const Pose flange = panda().forward(q, Frame::kFlange);
  EXPECT_LT((flange.translation() - Eigen::Vector3d(0.3069, 0.0, 0.5903)).norm(), 1e-4);
  const Pose tcp = panda().forward(q, Frame::kTcp);
  EXPECT_LT((tcp.translation() - Eigen::Vector3d(0.3069, 0.0, 0.4869)).norm(), 1e-4);
  EXPECT_LT((tcp.linear() - Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix())
                .cwiseAbs()
                .maxCoeff(),
            1e-9);
}

TEST(PandaForwardKinematics, LinkPosesEndAtTheFlangeAndFramesChain) {
  Rng rng = make_rng(7, "fk");
  for (int n = 0; n < 20; ++n) {
    const Joints q = panda().random_configuration(rng);
    const auto links = panda().link_poses(q);
    EXPECT_LT(
        (links[7].matrix() - panda().forward(q, Frame::kFlange).matrix()).cwiseAbs().maxCoeff(),
        1e-12);
    const Pose tcp = panda().forward(q, Frame::kTcp);
    const Pose hand = panda().forward(q, Frame::kHand);
    EXPECT_LT((tcp.translation() - hand * Eigen::Vector3d(0, 0, 0.1034)).norm(), 1e-12);
    EXPECT_LT((tcp.linear() - hand.linear()).cwiseAbs().maxCoeff(), 1e-12);
    // Joint 1 turns about the base z axis at the base origin.
    EXPECT_LT((links[0].linear().col(2) - Eigen::Vector3d::UnitZ()).norm(), 1e-12);
  }
}

TEST(PandaCamera, OpticalAxisIsTheApproachAxis) {
  Rng rng = make_rng(8, "cam");
  const Joints q = panda().random_configuration(rng);
  const Pose cam = panda().forward(q, Frame::kCamera);
  const Pose hand = panda().forward(q, Frame::kHand);
  EXPECT_LT((cam.linear().col(2) - hand.linear().col(2)).norm(), 1e-12);
}

// The camera must not see its own fingers: every corner of both finger pads and finger bodies,
// at any opening, projects outside the D435 depth image (or lies behind the camera).
TEST(PandaCamera, FingersStayOutOfTheImage) {
  const RobotDescription& d = panda().description();
  const PinholeIntrinsics K;
  const Pose T_camera_hand = d.T_hand_camera.inverse();
  for (double opening : {0.0, 0.04, 0.08})
    for (int side : {-1, 1})
      for (double dx : {-1.0, 1.0})
        for (double dy : {0.0, 1.0})
          for (double z : {d.hand.finger_origin_z, 0.0944, 0.1129}) {
            // Finger body: from its inner face (y = opening/2) outward by the pad thickness.
            const Eigen::Vector3d p_hand(dx * 0.5 * d.hand.pad_size.x(),
                                         side * (0.5 * opening + dy * d.hand.pad_size.y()), z);
            const Eigen::Vector3d p = T_camera_hand * p_hand;
            if (p.z() <= 0) continue;
            EXPECT_FALSE(K.in_image(K.project(p))) << "finger point " << p_hand.transpose();
          }
}

// --- Jacobian ---------------------------------------------------------------------------------

TEST(PandaJacobian, MatchesFiniteDifferencesForEveryFrame) {
  Rng rng = make_rng(9, "jac");
  const double h = 1e-6;
  for (Frame f : {Frame::kFlange, Frame::kHand, Frame::kTcp, Frame::kCamera})
    for (int n = 0; n < 10; ++n) {
      const Joints q = panda().random_configuration(rng, 0.01);
      const Jacobian J = panda().jacobian(q, f);
      const Pose T0 = panda().forward(q, f);
      for (int i = 0; i < 7; ++i) {
        Joints qp = q, qm = q;
        qp[i] += h;
        qm[i] -= h;
        const Pose Tp = panda().forward(qp, f), Tm = panda().forward(qm, f);
        const Eigen::Vector3d v = (Tp.translation() - Tm.translation()) / (2 * h);
        const Eigen::AngleAxisd dr(Tp.linear() * Tm.linear().transpose());
        const Eigen::Vector3d w = dr.angle() * dr.axis() / (2 * h);
        EXPECT_LT((J.block<3, 1>(0, i) - v).norm(), 1e-6) << frame_name(f) << " joint " << i + 1;
        EXPECT_LT((J.block<3, 1>(3, i) - w).norm(), 1e-6) << frame_name(f) << " joint " << i + 1;
      }
      (void)T0;
    }
}

// --- limits -----------------------------------------------------------------------------------

TEST(PandaLimits, ClampAndRandomConfigurationsStayInside) {
  Rng rng = make_rng(10, "lim");
  for (int n = 0; n < 100; ++n) {
    EXPECT_TRUE(panda().within_limits(panda().random_configuration(rng)));
    Joints wild;
    for (int i = 0; i < 7; ++i) wild[i] = uniform(rng, -6.0, 6.0);
    EXPECT_TRUE(panda().within_limits(panda().clamp_to_limits(wild)));
    const Joints inner = panda().clamp_to_limits(wild, 0.1);
    EXPECT_TRUE((inner.array() >= panda().limits().lower.array() + 0.1 - 1e-12).all());
  }
  Joints over = panda().ready();
  over[3] = -0.05;  // above J4's upper limit -0.0698
  EXPECT_FALSE(panda().within_limits(over));
}

// --- inverse kinematics -----------------------------------------------------------------------

void expect_round_trip(Frame frame, const Joints& seed, int count, std::uint64_t seed_value) {
  Rng rng = make_rng(seed_value, "ik-round-trip");
  int failures = 0;
  for (int n = 0; n < count; ++n) {
    const Joints q_true = panda().random_configuration(rng);
    const Pose target = panda().forward(q_true, frame);
    IkReport report;
    const auto q = panda().solve_ik(target, frame, seed, IkOptions(), &report);
    if (!q) {
      ++failures;
      ADD_FAILURE() << "pose " << n << " from q = " << q_true.transpose() << ": " << report.reason;
      continue;
    }
    EXPECT_TRUE(panda().within_limits(*q));
    const Pose reached = panda().forward(*q, frame);
    EXPECT_LT(translation_distance(reached, target), 1e-3);
    EXPECT_LT(rad_to_deg(rotation_distance(reached, target)), 0.1);
  }
  EXPECT_EQ(failures, 0);
}

TEST(PandaInverseKinematics, RoundTripOn1000RandomReachableTcpPoses) {
  expect_round_trip(Frame::kTcp, panda().ready(), 1000, 1);
}

TEST(PandaInverseKinematics, RoundTripOnRandomReachableCameraPoses) {
  expect_round_trip(Frame::kCamera, panda().active_grasp_start(), 300, 2);
}

TEST(PandaInverseKinematics, AnalyticSolverRecoversTheGeneratingConfiguration) {
  Rng rng = make_rng(11, "analytic");
  for (int n = 0; n < 300; ++n) {
    const Joints q = panda().random_configuration(rng);
    const Pose T = panda().forward(q, Frame::kFlange);
    const auto solutions = panda().analytic_ik(T, q[6], q);
    ASSERT_FALSE(solutions.empty());
    EXPECT_LE(solutions.size(), 16u);
    bool found = false;
    for (const Joints& s : solutions) {
      EXPECT_TRUE(panda().within_limits(s));
      EXPECT_LT(translation_distance(panda().forward(s, Frame::kFlange), T), 1e-9);
      EXPECT_DOUBLE_EQ(s[6], q[6]);
      found = found || (s - q).norm() < 1e-6;
    }
    EXPECT_TRUE(found) << q.transpose();
  }
}

TEST(PandaInverseKinematics, SolutionStaysNearANearbySeed) {
  Rng rng = make_rng(12, "near");
  for (int n = 0; n < 50; ++n) {
    const Joints q_true = panda().random_configuration(rng, 0.2);
    Joints seed = q_true;
    for (int i = 0; i < 7; ++i) seed[i] += uniform(rng, -0.05, 0.05);
    IkReport report;
    const auto q = panda().solve_ik(panda().forward(q_true, Frame::kTcp), Frame::kTcp, seed,
                                    IkOptions(), &report);
    ASSERT_TRUE(q) << report.reason;
    EXPECT_LT((*q - q_true).cwiseAbs().maxCoeff(), 0.2);
    EXPECT_EQ(report.method, "dls-seed");
  }
}

TEST(PandaInverseKinematics, RespectsTheLimitMargin) {
  Rng rng = make_rng(13, "margin");
  IkOptions opt;
  opt.limit_margin = 0.1;
  for (int n = 0; n < 50; ++n) {
    const Joints q_true = panda().random_configuration(rng, 0.15);
    const auto q =
        panda().solve_ik(panda().forward(q_true, Frame::kTcp), Frame::kTcp, panda().ready(), opt);
    ASSERT_TRUE(q);
    EXPECT_TRUE((q->array() >= panda().limits().lower.array() + 0.1 - 1e-12).all());
    EXPECT_TRUE((q->array() <= panda().limits().upper.array() - 0.1 + 1e-12).all());
  }
}

TEST(PandaInverseKinematics, IsDeterministic) {
  Rng rng = make_rng(14, "det");
  for (int n = 0; n < 20; ++n) {
    const Pose target = panda().forward(panda().random_configuration(rng), Frame::kCamera);
    const auto a = panda().solve_ik(target, Frame::kCamera, panda().ready());
    const auto b = panda().solve_ik(target, Frame::kCamera, panda().ready());
    ASSERT_EQ(a.has_value(), b.has_value());
    if (a) {
      EXPECT_EQ(*a, *b);
    }
  }
}

TEST(PandaInverseKinematics, FailsBeyondReachWithAReason) {
  Pose target = Pose::Identity();
  target.translation() = Eigen::Vector3d(1.2, 0.0, 0.3);
  IkReport report;
  EXPECT_FALSE(panda().solve_ik(target, Frame::kTcp, panda().ready(), IkOptions(), &report));
  EXPECT_FALSE(report.success);
  EXPECT_NE(report.reason.find("beyond reach"), std::string::npos) << report.reason;
}

// With every joint confined to +-0.02 rad around "ready", the TCP can move at most
// sum(0.02 * lever arm) < 0.15 m; a target 0.3 m away is unreachable within the limits although
// the unconstrained arm reaches it easily.
TEST(PandaInverseKinematics, FailsWhenOnlyTheJointLimitsForbidTheTarget) {
  RobotDescription d = panda().description();
  d.limits.lower = d.ready.array() - 0.02;
  d.limits.upper = d.ready.array() + 0.02;
  const PandaModel narrow(d);
  Pose target = panda().forward(d.ready, Frame::kTcp);
  target.translation() += Eigen::Vector3d(0.3, 0.0, 0.0);
  ASSERT_TRUE(panda().solve_ik(target, Frame::kTcp, d.ready));
  IkReport report;
  EXPECT_FALSE(narrow.solve_ik(target, Frame::kTcp, d.ready, IkOptions(), &report));
  EXPECT_NE(report.reason.find("no solution within the joint limits"), std::string::npos)
      << report.reason;
  EXPECT_GT(report.position_error, 0.1);
}

TEST(PandaInverseKinematics, RejectsNonFiniteInput) {
  Pose bad = Pose::Identity();
  bad.translation().x() = std::nan("");
  IkReport report;
  EXPECT_FALSE(panda().solve_ik(bad, Frame::kTcp, panda().ready(), IkOptions(), &report));
  EXPECT_FALSE(report.reason.empty());
  Joints seed = panda().ready();
  seed[2] = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(
      panda().solve_ik(panda().forward(panda().ready()), Frame::kTcp, seed, IkOptions(), &report));
  EXPECT_NE(report.reason.find("seed"), std::string::npos);
}

// --- Cartesian velocity controller ------------------------------------------------------------

TEST(CartesianVelocityController, ReachesAStaticTargetAtCappedSpeed) {
  const CartesianVelocityController ctl(panda(), Frame::kCamera);
  Joints q_goal = panda().ready();
  q_goal[0] += 0.4;
  q_goal[3] += 0.3;
  q_goal[5] -= 0.2;
  const Pose target = panda().forward(q_goal, Frame::kCamera);
  Joints q = panda().ready();
  const double dt = 0.01;
  double max_v = 0.0, max_w = 0.0;
  for (int k = 0; k < 3000; ++k) {
    const Pose before = panda().forward(q, Frame::kCamera);
    const Joints dq = ctl.joint_velocities(q, target, dt);
    q += dq * dt;
    const Pose after = panda().forward(q, Frame::kCamera);
    max_v = std::max(max_v, translation_distance(before, after) / dt);
    max_w = std::max(max_w, rotation_distance(before, after) / dt);
  }
  const Pose reached = panda().forward(q, Frame::kCamera);
  EXPECT_LT(translation_distance(reached, target), 1e-4);
  EXPECT_LT(rotation_distance(reached, target), 1e-3);
  EXPECT_LT(max_v, 0.05 * 1.02);  // first-order integration of a capped twist
  EXPECT_GT(max_v, 0.05 * 0.9);   // and the cap is actually used
  EXPECT_LT(max_w, 0.5 * 1.02);
}

TEST(CartesianVelocityController, TracksAHemisphereArcAndConverges) {
  const Eigen::Vector3d c(0.5, 0.0, 0.1);
  // Both views are reachable with the upright image (az 180 el 40 itself is not: see PLANNING.md).
  const Pose start = hemisphere_view(c, 0.45, deg_to_rad(150), deg_to_rad(40));
  const Pose end = hemisphere_view(c, 0.45, deg_to_rad(100), deg_to_rad(65));
  const HemisphereArc arc(c, start, end);
  IkReport report;
  auto q0 = panda().solve_ik(start, Frame::kCamera, panda().ready(), IkOptions(), &report);
  ASSERT_TRUE(q0) << report.reason;
  CartesianControllerOptions opt;
  opt.max_linear_speed = 0.08;  // room above the path speed to correct errors
  const CartesianVelocityController ctl(panda(), Frame::kCamera, opt);
  const double speed = 0.05, dt = 0.005;
  Joints q = *q0;
  double worst = 0.0, s = 0.0;
  for (; s < arc.length(); s += speed * dt) {
    const Joints dq = ctl.joint_velocities(q, arc.at(s), dt, arc.velocity(s, speed));
    q += dq * dt;
    ASSERT_TRUE(panda().within_limits(q));
    worst = std::max(
        worst, translation_distance(panda().forward(q, Frame::kCamera), arc.at(s + speed * dt)));
  }
  EXPECT_LT(worst, 0.005);  // the feed-forward keeps the lag small
  for (int k = 0; k < 400; ++k) q += ctl.joint_velocities(q, end, dt) * dt;
  EXPECT_LT(translation_distance(panda().forward(q, Frame::kCamera), end), 1e-4);
  EXPECT_LT(rotation_distance(panda().forward(q, Frame::kCamera), end), 1e-3);
}

TEST(CartesianVelocityController, NeverExceedsJointLimitsEvenForAnUnreachableTarget) {
  CartesianControllerOptions opt;
  opt.max_linear_speed = 0.5;
  opt.max_angular_speed = 2.0;
  const CartesianVelocityController ctl(panda(), Frame::kTcp, opt);
  Pose far = Pose::Identity();
  far.translation() =
      Eigen::Vector3d(1.5, 0.8, -0.5);  // out of reach: the arm stretches into limits
  far.linear() = Eigen::AngleAxisd(2.5, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  Joints q = panda().ready();
  const double dt = 0.01;
  const JointLimits& lim = panda().limits();
  for (int k = 0; k < 2000; ++k) {
    const Joints dq = ctl.joint_velocities(q, far, dt);
    ASSERT_TRUE((dq.cwiseAbs().array() <= lim.velocity.array() + 1e-12).all()) << dq.transpose();
    q += dq * dt;
    ASSERT_TRUE(panda().within_limits(q)) << "step " << k << ": " << q.transpose();
  }
}

TEST(CartesianVelocityController, TwistIsCappedAndProportionalNearTheTarget) {
  const CartesianVelocityController ctl(panda(), Frame::kTcp);
  const Pose a = Pose::Identity();
  Pose b = Pose::Identity();
  b.translation() = Eigen::Vector3d(1.0, 0.0, 0.0);
  EXPECT_NEAR(ctl.twist(a, b).head<3>().norm(), 0.05, 1e-12);
  b.translation() = Eigen::Vector3d(0.01, 0.0, 0.0);  // 2/s * 1 cm = 2 cm/s, below the cap
  EXPECT_NEAR(ctl.twist(a, b).head<3>().x(), 0.02, 1e-12);
  b.linear() = Eigen::AngleAxisd(3.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_NEAR(ctl.twist(a, b).tail<3>().norm(), 0.5, 1e-12);
}

// --- hemisphere arc ---------------------------------------------------------------------------

TEST(HemisphereArc, StaysOnTheSphereLookingAtTheCentre) {
  const Eigen::Vector3d c(0.5, 0.0, 0.1);
  const Pose a = hemisphere_view(c, 0.45, deg_to_rad(180), deg_to_rad(40));
  Pose b = hemisphere_view(c, 0.45, deg_to_rad(60), deg_to_rad(25));
  b.linear() =
      b.linear() * Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()).toRotationMatrix();  // rolled
  const HemisphereArc arc(c, a, b);
  const double angle =
      std::acos((a.translation() - c).normalized().dot((b.translation() - c).normalized()));
  EXPECT_NEAR(arc.length(), 0.45 * angle, 1e-12);
  EXPECT_LT((arc.at(0).matrix() - a.matrix()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((arc.at(arc.length()).matrix() - b.matrix()).cwiseAbs().maxCoeff(), 1e-9);
  double prev_roll = 0.0;
  for (int k = 0; k <= 20; ++k) {
    const Pose T = arc.at(arc.length() * k / 20.0);
    EXPECT_NEAR((T.translation() - c).norm(), 0.45, 1e-12);
    EXPECT_LT((T.linear().col(2) - (c - T.translation()).normalized()).norm(), 1e-9);
    // Roll relative to the upright view at the same place grows linearly from 0 to 0.7.
    const Pose upright = look_at(T.translation(), c);
    const Eigen::Matrix3d d = upright.linear().transpose() * T.linear();
    const double roll = std::atan2(d(1, 0), d(0, 0));
    if (k > 0) {
      EXPECT_GE(roll, prev_roll - 1e-9);
    }
    prev_roll = roll;
  }
  EXPECT_NEAR(prev_roll, 0.7, 1e-9);
}

TEST(HemisphereArc, VelocityMatchesFiniteDifferences) {
  const Eigen::Vector3d c(0.5, 0.0, 0.1);
  const Pose a = hemisphere_view(c, 0.45, deg_to_rad(200), deg_to_rad(30));
  Pose b = hemisphere_view(c, 0.40, deg_to_rad(90), deg_to_rad(70));
  b.linear() = b.linear() * Eigen::AngleAxisd(-0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const HemisphereArc arc(c, a, b);
  const double speed = 0.05, s = 0.3 * arc.length(), h = 1e-6;
  const Twist v = arc.velocity(s, speed);
  const Pose p = arc.at(s + speed * h), m = arc.at(s - speed * h);
  EXPECT_LT((v.head<3>() - (p.translation() - m.translation()) / (2 * h)).norm(), 1e-6);
  const Eigen::AngleAxisd dr(p.linear() * m.linear().transpose());
  EXPECT_LT((v.tail<3>() - dr.angle() * dr.axis() / (2 * h)).norm(), 1e-6);
}

TEST(HemisphereArc, OppositeViewsGoOverTheTop) {
  const Eigen::Vector3d c(0.5, 0.0, 0.1);
  const Pose a = hemisphere_view(c, 0.45, 0.0, 0.0);
  const Pose b = hemisphere_view(c, 0.45, M_PI, 0.0);
  const HemisphereArc arc(c, a, b);
  EXPECT_NEAR(arc.length(), 0.45 * M_PI, 1e-9);
  EXPECT_NEAR(arc.at(0.5 * arc.length()).translation().z(), 0.1 + 0.45, 1e-9);
  EXPECT_THROW(HemisphereArc(c, Pose(Eigen::Translation3d(c)), b), InputError);
}

}  // namespace
}  // namespace nbvgrasp::robot
