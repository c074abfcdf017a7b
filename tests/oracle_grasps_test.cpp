// Oracle grasps (sim::sample_oracle_grasps): antipodal grasps on the true mesh, free of the scene.

#include <gtest/gtest.h>

#include <cmath>

#include "nbvgrasp/backends/register_backends.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/experiment/backend_comparison.hpp"
#include "nbvgrasp/experiment/oracle_grasps.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "physics_test_util.hpp"

namespace nbvgrasp {
namespace {

TEST(OracleGrasps, BoxAloneGetsAntipodalTopGraspsAcrossItsFaces) {
  const ObjectCatalog catalog = test::physics_catalog();
  sim::Scene s = test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.025}, 0.3));
  s.target_index = 0;
  const auto grasps = sim::sample_oracle_grasps(s, catalog);
  ASSERT_FALSE(grasps.empty());
  const grasp::Grasp& best = grasps.front();
  EXPECT_NEAR(best.width, 0.05, 1e-6);
  EXPECT_GT(best.approach().dot(Eigen::Vector3d(0, 0, -1)), 0.99);
  // Closing across two opposite faces: along the box's rotated x or y axis.
  const Eigen::Vector3d x(std::cos(0.3), std::sin(0.3), 0), y(-std::sin(0.3), std::cos(0.3), 0);
  EXPECT_GT(std::max(std::abs(best.closing().dot(x)), std::abs(best.closing().dot(y))), 0.99);
  for (std::size_t i = 1; i < grasps.size(); ++i)
    EXPECT_LE(grasps[i].quality, grasps[i - 1].quality);
  // The same seed gives the same grasps.
  const auto again = sim::sample_oracle_grasps(s, catalog);
  ASSERT_EQ(again.size(), grasps.size());
  EXPECT_EQ(again.front().pose.matrix(), best.pose.matrix());
}

TEST(OracleGrasps, GraspsThatWouldHitANeighbourAreLeftOut) {
  ObjectCatalog catalog = test::physics_catalog();
  test::add_box(&catalog, "wall", Eigen::Vector3d(0.01, 0.2, 0.1), 0.5);
  // A wall 8 mm from the box's +x face: no finger fits there, so nothing closes along x.
  sim::Scene s = test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.025}));
  s.objects.push_back({"wall", test::make_pose({0.5 + 0.025 + 0.008 + 0.005, 0.0, 0.05})});
  s.target_index = 0;
  const auto grasps = sim::sample_oracle_grasps(s, catalog);
  ASSERT_FALSE(grasps.empty());
  for (const auto& g : grasps) EXPECT_LT(std::abs(g.closing().x()), 0.5) << g.closing().transpose();
}

TEST(OracleGrasps, NoTargetIsAClearError) {
  const ObjectCatalog catalog = test::physics_catalog();
  const sim::Scene s = test::one_object_scene("box5", test::make_pose({0.5, 0.0, 0.025}));
  EXPECT_THROW(sim::sample_oracle_grasps(s, catalog), InputError);
}

TEST(OracleGrasps, TheBestOracleGraspOfACanHoldsItOnBothEngines) {
  backends::register_builtin_backends();
  const ObjectCatalog catalog = test::physics_catalog();
  const robot::PandaModel model = robot::PandaModel::load_default();
  const ObjectInfo& info = catalog.get("005_tomato_soup_can");
  sim::Scene s = test::one_object_scene("005_tomato_soup_can",
                                        test::make_pose({0.5, 0.0, 0.0005 - info.bbox_min.z()}));
  s.target_index = 0;
  s.target_class = info.class_name;
  const auto grasps = sim::sample_oracle_grasps(s, catalog);
  ASSERT_FALSE(grasps.empty());
  sim::CompareOptions o;
  const sim::GraspComparison c = sim::compare_grasp(s, catalog, model, Config(), grasps.front(), o);
  for (const auto& r : c.runs)
    EXPECT_TRUE(r.outcome.success()) << r.backend << ": " << r.outcome.message;
}

}  // namespace
}  // namespace nbvgrasp
