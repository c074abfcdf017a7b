// The closed loop's robot-independent parts: ViewMotion on the kinematic model,
// ActiveGraspPlanner's tick rules (budget, single view, exclusion near earlier ticks, min gain, the
// target-contact check).

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/loop/active_grasp_planner.hpp"
#include "nbvgrasp/loop/view_motion.hpp"
#include "nbvgrasp/perception/detector.hpp"
#include "nbvgrasp/planning/view_sampler.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "perception_test_scenes.hpp"

namespace nbvgrasp::loop {
namespace {

const std::string kData = NBVGRASP_TEST_DATA_DIR;

const robot::PandaModel& panda() {
  static const robot::PandaModel m(robot::load_robot_description(kData + "/robots/panda.yaml"));
  return m;
}

struct Start {
  planning::ViewCandidate initial;
  std::vector<planning::ViewCandidate> candidates;
};

const Start& start() {
  static const Start s = [] {
    const Config c;
    planning::ViewSampler sampler(planning::ViewSamplerOptions::from_config(c),
                                  [](const Pose& T, const planning::Joints& seed) {
                                    return panda().solve_ik(T, robot::Frame::kCamera, seed);
                                  });
    Start out;
    out.initial = sampler.initial_view(panda().active_grasp_start());
    out.candidates = sampler.sample(out.initial.q);
    return out;
  }();
  return s;
}

// Integrates the commanded joint velocities on the kinematic model (a perfect velocity-controlled
// arm) until the motion holds or `max_time` passes; returns the time taken.
double drive(ViewMotion& motion, robot::Joints& q, double dt, double max_time) {
  double t = 0.0;
  while (t < max_time) {
    const auto v = motion.command(q);
    if (!v) break;
    q += *v * dt;
    t += dt;
  }
  return t;
}

TEST(ViewMotion, ReachesEveryCandidateFromTheInitialView) {
  const Config c;
  int reached = 0;
  for (const planning::ViewCandidate& x_d : start().candidates) {
    robot::Joints q = start().initial.q;
    ViewMotion motion(panda(), c, 0.01);
    motion.set_target(x_d.T_world_camera, q);
    const double t = drive(motion, q, 0.01, 60.0);
    EXPECT_TRUE(motion.holding()) << "candidate " << x_d.index << " after " << t << " s";
    if (motion.at(q, x_d.T_world_camera)) ++reached;
  }
  EXPECT_EQ(reached, static_cast<int>(start().candidates.size()));
}

TEST(ViewMotion, CartesianSpeedStaysNearTheLinearVelocity) {
  const Config c;
  const planning::ViewCandidate& x_d = start().candidates.front();
  robot::Joints q = start().initial.q;
  ViewMotion motion(panda(), c, 0.01);
  motion.set_target(x_d.T_world_camera, q);
  Eigen::Vector3d prev = panda().forward(q, robot::Frame::kCamera).translation();
  double peak = 0.0;
  for (int k = 0; k < 200; ++k) {
    const auto v = motion.command(q);
    if (!v || motion.mode() != ViewMotion::Mode::kCartesian) break;
    q += *v * 0.01;
    const Eigen::Vector3d p = panda().forward(q, robot::Frame::kCamera).translation();
    peak = std::max(peak, (p - prev).norm() / 0.01);
    prev = p;
  }
  EXPECT_GT(peak, 0.5 * c.motion.linear_velocity);
  EXPECT_LE(peak, 2.0 * c.motion.linear_velocity + 1e-9);  // the controller's cap
}

TEST(ViewMotion, ANewTargetRestartsFromWhereTheCameraIs) {
  const Config c;
  ASSERT_GE(start().candidates.size(), 2u);
  robot::Joints q = start().initial.q;
  ViewMotion motion(panda(), c, 0.01);
  motion.set_target(start().candidates[0].T_world_camera, q);
  drive(motion, q, 0.01, 1.0);  // one tick toward the first target
  EXPECT_FALSE(motion.holding());
  motion.set_target(start().candidates[1].T_world_camera, q);
  drive(motion, q, 0.01, 60.0);
  EXPECT_TRUE(motion.at(q, start().candidates[1].T_world_camera));
}

// ---- The target-contact check on a fused map ----

// A target in two parts (two 4 cm boxes of the class, 12 cm apart) with a neighbour of another
// class between them: B_t spans all three, so eq. 6 passes grasps on the neighbour. Fused from a
// ring of oblique views and the top view; returns the valid grasps the tick hands to the
// reachability check, and the tick.
struct SplitTargetTick {
  std::vector<grasp::Grasp> valid;
  TickResult tick;
};

SplitTargetTick tick_on_split_target(int target_contact_voxels) {
  Config c;
  c.grasp.target_contact_voxels = target_contact_voxels;
  ActiveGraspPlanner planner(c, "lemon", 0);
  planner.set_candidates(start().candidates);
  test::AnalyticScene scene;
  scene.table = true;
  const Eigen::Vector3d half(0.02, 0.02, 0.025);
  scene.shapes = {test::box({0.44, 0.0, 0.025}, half, "lemon"),
                  test::box({0.56, 0.0, 0.025}, half, "lemon"),
                  test::box({0.50, 0.0, 0.025}, half, "cube")};
  const Eigen::Vector3d centre(0.5, 0.0, 0.025);
  std::vector<Pose> views = test::ring_views(centre, 0.45, 8, 50.0, false, false);
  views.push_back(look_at(centre + Eigen::Vector3d(0, 0, 0.45), centre, Eigen::Vector3d::UnitX()));
  for (const Pose& T : views) {
    const perception::Observation obs = scene.render(c.camera.intrinsics, T);
    Mask mask = perception::instance_mask(obs.instance, 2);
    const Mask second = perception::instance_mask(obs.instance, 3);
    for (std::size_t i = 0; i < mask.data.size(); ++i) mask.data[i] |= second.data[i];
    planner.integrate(obs, {{"lemon", 0.9, mask}});
  }
  SplitTargetTick out;
  out.tick = planner.tick(views.back(), [&out](const std::vector<grasp::Grasp>& g) {
    out.valid = g;
    return g;
  });
  return out;
}

bool on_neighbour(const grasp::Grasp& g) { return std::abs(g.position().x() - 0.50) < 0.02; }

TEST(ActiveGraspPlanner, EquationSixAlonePassesGraspsOnANeighbourInsideBt) {
  const SplitTargetTick t = tick_on_split_target(-1);
  int neighbour = 0;
  for (const grasp::Grasp& g : t.valid) neighbour += on_neighbour(g);
  EXPECT_GT(neighbour, 0);  // otherwise the check below would have nothing to remove
  EXPECT_EQ(t.tick.off_target_grasps, 0);
}

TEST(ActiveGraspPlanner, TargetContactDropsTheNeighboursGraspsAndKeepsTheTargets) {
  const SplitTargetTick off = tick_on_split_target(-1);
  const SplitTargetTick on = tick_on_split_target(1);
  ASSERT_FALSE(on.valid.empty());
  for (const grasp::Grasp& g : on.valid) EXPECT_FALSE(on_neighbour(g)) << g.position().transpose();
  EXPECT_EQ(on.tick.off_target_grasps + static_cast<int>(on.valid.size()),
            static_cast<int>(off.valid.size()));
}

// ---- ActiveGraspPlanner without perception: an empty map ----

TEST(ActiveGraspPlanner, ViewBudgetEndsTheLoop) {
  Config c;
  c.planner.max_views = 3;
  ActiveGraspPlanner planner(c, "soup_can", 0);
  planner.set_candidates(start().candidates);
  EXPECT_EQ(planner.tick(start().initial.T_world_camera).decision, TickResult::Decision::kMove);
  EXPECT_EQ(planner.tick(start().initial.T_world_camera).decision, TickResult::Decision::kMove);
  const TickResult last = planner.tick(start().initial.T_world_camera);
  EXPECT_EQ(last.decision, TickResult::Decision::kAbort);
  EXPECT_EQ(last.tick, 3);
}

TEST(ActiveGraspPlanner, SingleViewPolicyAbortsWithoutAGraspAtTheFirstTick) {
  Config c;
  c.planner.policy = "initial";
  ActiveGraspPlanner planner(c, "soup_can", 0);
  planner.set_candidates(start().candidates);
  const TickResult t = planner.tick(start().initial.T_world_camera);
  EXPECT_EQ(t.decision, TickResult::Decision::kAbort);
  EXPECT_FALSE(t.grasp.has_value());
}

TEST(ActiveGraspPlanner, NeverTargetsACandidateNearAnEarlierTick) {
  Config c;
  c.planner.policy = "random";
  c.planner.reached_radius = 0.2;  // wide, so that the rule bites on every draw
  ActiveGraspPlanner planner(c, "soup_can", 7);
  planner.set_candidates(start().candidates);
  std::vector<Pose> ticks;
  for (int k = 0; k < 6; ++k) {
    // The camera "arrives" at each target before the next tick.
    const Pose here =
        ticks.empty()
            ? start().initial.T_world_camera
            : start().candidates[static_cast<std::size_t>(planner.target())].T_world_camera;
    ticks.push_back(here);
    const TickResult t = planner.tick(here);
    if (t.decision != TickResult::Decision::kMove) break;
    const Pose& x_d = start().candidates[static_cast<std::size_t>(t.target)].T_world_camera;
    for (const Pose& p : ticks) EXPECT_GT(translation_distance(x_d, p), c.planner.reached_radius);
  }
}

TEST(ActiveGraspPlanner, NoGainLeftAfterTTicksEndsExploration) {
  // An empty map has no rear-side voxel anywhere: after T ticks the min-gain rule ends the loop
  // (abort: there is no grasp), long before the view budget.
  Config c;
  c.grasp.stability_window = 2;
  ActiveGraspPlanner planner(c, "soup_can", 0);
  planner.set_candidates(start().candidates);
  EXPECT_EQ(planner.tick(start().initial.T_world_camera).decision, TickResult::Decision::kMove);
  const TickResult t = planner.tick(start().initial.T_world_camera);
  EXPECT_EQ(t.decision, TickResult::Decision::kAbort);
  EXPECT_NE(t.reason.find("gain"), std::string::npos) << t.reason;
}

}  // namespace
}  // namespace nbvgrasp::loop
