// SemanticGrid: eq. 1 updates, S_t monotone, B_t (Fig. 3), exports.

#include <filesystem>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/npy.hpp"
#include "nbvgrasp/core/rng.hpp"
#include "nbvgrasp/perception/detector.hpp"
#include "nbvgrasp/perception/semantic_grid.hpp"
#include "perception_test_scenes.hpp"

namespace nbvgrasp {
namespace {

using perception::Detection;
using perception::Observation;
using perception::SemanticGrid;

const Eigen::Vector3d kCenter(0.5, 0.0, 0.1);
GridSpec workspace() { return GridSpec(Eigen::Vector3d(0.35, -0.15, -0.05), 0.3, 40); }

// Camera 1 m above W looking down at a flat surface at height z0 (inside W): pixel (u, v) sees a
// known point, so masks map to known voxels.
Observation flat_frame(double z0 = 0.0731) {
  Observation obs;
  obs.T_world_camera = look_at(Eigen::Vector3d(0.5, 0.0, 1.1), kCenter, Eigen::Vector3d::UnitX());
  obs.depth = DepthImage(obs.intrinsics.width, obs.intrinsics.height, static_cast<float>(1.1 - z0));
  return obs;
}

Mask rect_mask(const Observation& obs, int u0, int v0, int u1, int v1) {
  Mask m(obs.depth.width, obs.depth.height, 0);
  for (int v = v0; v < v1; ++v)
    for (int u = u0; u < u1; ++u) m.at(u, v) = 1;
  return m;
}

// Voxel that pixel (u, v) of the flat frame lands in.
VoxelIndex voxel_of_pixel(const Observation& obs, int u, int v) {
  const Eigen::Vector3d p =
      obs.T_world_camera * obs.intrinsics.back_project(u, v, obs.depth.at(u, v));
  return workspace().voxel_of(p);
}

TEST(SemanticGrid, EmptyWhenNothingDetected) {
  SemanticGrid g(workspace());
  g.integrate(flat_frame(), {}, 0.3);
  EXPECT_TRUE(g.bounding_box().empty());
  EXPECT_EQ(g.bounding_box().count(), 0);
  EXPECT_EQ(g.labelled_count(), 0u);
  EXPECT_FALSE(g.contains(kCenter));
  EXPECT_TRUE(g.bounding_box("mug").empty());
}

TEST(SemanticGrid, MaskPixelsLabelTheirVoxels) {
  SemanticGrid g(workspace());
  const Observation obs = flat_frame();
  g.integrate(obs, {{"mug", 0.7, rect_mask(obs, 300, 220, 340, 260)}}, 0.3);
  const VoxelIndex v = voxel_of_pixel(obs, 320, 240);
  EXPECT_EQ(g.label(v), g.find_label("mug"));
  EXPECT_EQ(g.label(v), 1);
  EXPECT_FLOAT_EQ(g.confidence(v), 0.7f);
  // 40 px at 1.027 m depth span 40 / 384.2 * 1.027 m = 10.7 cm, about 14-15 voxels a side.
  const VoxelBox b = g.bounding_box();
  EXPECT_EQ(b.lo.z(), b.hi.z());
  EXPECT_EQ(b.lo.z(), v.z());
  EXPECT_NEAR(b.hi.x() - b.lo.x() + 1, 40 / 384.2 * 1.0269 / 0.0075, 1.5);
  EXPECT_EQ(static_cast<std::int64_t>(g.labelled_count()),
            b.count());  // a full rectangle of voxels
  EXPECT_EQ(g.labelled_count("mug"), g.labelled_count());
  EXPECT_EQ(g.bounding_box("mug"), b);
  EXPECT_TRUE(g.contains(workspace().voxel_center(v)));
  EXPECT_FALSE(g.contains(workspace().voxel_center(v) + Eigen::Vector3d(0, 0, 0.02)));
}

TEST(SemanticGrid, HigherConfidenceReplaces) {
  SemanticGrid g(workspace());
  const Observation obs = flat_frame();
  const Mask m = rect_mask(obs, 310, 230, 330, 250);
  g.integrate(obs, {{"mug", 0.5, m}}, 0.3);
  g.integrate(obs, {{"bowl", 0.8, m}}, 0.3);
  const VoxelIndex v = voxel_of_pixel(obs, 320, 240);
  EXPECT_EQ(g.label(v), g.find_label("bowl"));
  EXPECT_FLOAT_EQ(g.confidence(v), 0.8f);
  EXPECT_EQ(g.labelled_count("mug"), 0u);
  EXPECT_TRUE(g.bounding_box("mug").empty());  // its voxels all moved to bowl
  EXPECT_EQ(g.bounding_box("bowl"), g.bounding_box());
}

TEST(SemanticGrid, LowerConfidenceKeeps) {
  SemanticGrid g(workspace());
  const Observation obs = flat_frame();
  const Mask m = rect_mask(obs, 310, 230, 330, 250);
  g.integrate(obs, {{"mug", 0.8, m}}, 0.3);
  g.integrate(obs, {{"bowl", 0.5, m}}, 0.3);
  const VoxelIndex v = voxel_of_pixel(obs, 320, 240);
  EXPECT_EQ(g.label(v), g.find_label("mug"));
  EXPECT_FLOAT_EQ(g.confidence(v), 0.8f);
  EXPECT_EQ(g.labelled_count("bowl"), 0u);
}

TEST(SemanticGrid, EqualConfidenceReplaces) {
  SemanticGrid g(workspace());
  const Observation obs = flat_frame();
  const Mask m = rect_mask(obs, 310, 230, 330, 250);
  g.integrate(obs, {{"mug", 0.6, m}}, 0.3);
  g.integrate(obs, {{"bowl", 0.6, m}}, 0.3);
  EXPECT_EQ(g.label(voxel_of_pixel(obs, 320, 240)), g.find_label("bowl"));
}

TEST(SemanticGrid, PartialOverlapRelabelsOnlyOverlapAndShrinksClassBox) {
  SemanticGrid g(workspace());
  const Observation obs = flat_frame();
  g.integrate(obs, {{"mug", 0.5, rect_mask(obs, 300, 230, 340, 250)}}, 0.3);
  const VoxelBox mug_before = g.bounding_box("mug");
  g.integrate(obs, {{"bowl", 0.9, rect_mask(obs, 320, 230, 340, 250)}}, 0.3);
  const VoxelBox mug_after = g.bounding_box("mug");
  const VoxelBox bowl = g.bounding_box("bowl");
  EXPECT_FALSE(mug_after.empty());
  EXPECT_LT(mug_after.count(), mug_before.count());
  EXPECT_EQ(g.bounding_box(), mug_before);  // B_t over all labels does not shrink
  EXPECT_EQ(g.labelled_count("mug") + g.labelled_count("bowl"), g.labelled_count());
  EXPECT_FALSE(bowl.empty());
}

TEST(SemanticGrid, TauPRejects) {
  SemanticGrid g(workspace());
  const Observation obs = flat_frame();
  const Mask m = rect_mask(obs, 310, 230, 330, 250);
  g.integrate(obs, {{"mug", 0.29, m}}, 0.3);
  EXPECT_EQ(g.labelled_count(), 0u);
  EXPECT_TRUE(g.bounding_box().empty());
  g.integrate(obs, {{"mug", 0.3, m}}, 0.3);  // >= tau_p is accepted
  EXPECT_GT(g.labelled_count(), 0u);
}

TEST(SemanticGrid, StMonotoneUnderRandomDetections) {
  SemanticGrid g(workspace());
  Rng rng = make_rng(7, "test");
  const Observation obs = flat_frame();
  std::vector<std::int32_t> prev = g.labels();
  VoxelBox prev_box;
  std::size_t prev_count = 0;
  const char* names[] = {"mug", "bowl", "can"};
  for (int step = 0; step < 30; ++step) {
    const int u0 = static_cast<int>(uniform_index(rng, 600)),
              v0 = static_cast<int>(uniform_index(rng, 440));
    const Mask m = rect_mask(obs, u0, v0, u0 + 40, v0 + 40);
    g.integrate(obs, {{names[step % 3], uniform(rng, 0.0, 1.0), m}}, 0.3);
    for (std::size_t i = 0; i < prev.size(); ++i)
      if (prev[i] != 0) {
        ASSERT_NE(g.labels()[i], 0) << "step " << step;
      }
    EXPECT_GE(g.labelled_count(), prev_count);
    if (!prev_box.empty()) {
      EXPECT_TRUE(g.bounding_box().contains(prev_box.lo));
      EXPECT_TRUE(g.bounding_box().contains(prev_box.hi));
    }
    prev = g.labels();
    prev_box = g.bounding_box();
    prev_count = g.labelled_count();
  }
  EXPECT_GT(prev_count, 0u);
}

TEST(SemanticGrid, InvalidDepthAndPointsOutsideWorkspaceAreIgnored) {
  SemanticGrid g(workspace());
  Observation obs = flat_frame();
  const Mask m = rect_mask(obs, 0, 0, 640, 480);
  for (int v = 0; v < 480; ++v)
    for (int u = 0; u < 640; ++u) {
      const int mod = (u + v) % 4;
      if (mod == 0) obs.depth.at(u, v) = std::numeric_limits<float>::quiet_NaN();
      if (mod == 1) obs.depth.at(u, v) = 0.0f;
      if (mod == 2) obs.depth.at(u, v) = 2.5f;  // beyond max depth
    }
  g.integrate(obs, {{"mug", 0.9, m}}, 0.3);
  // Only the valid quarter of the pixels labels voxels, and only those whose point lies in W
  // (the image covers +-0.64 m, W only +-0.15 m).
  const VoxelBox b = g.bounding_box();
  ASSERT_FALSE(b.empty());
  EXPECT_EQ(b.lo.x(), 0);
  EXPECT_EQ(b.hi.x(), 39);
  EXPECT_EQ(b.lo.y(), 0);
  EXPECT_EQ(b.hi.y(), 39);
  EXPECT_EQ(b.lo.z(), b.hi.z());
  Observation far = flat_frame(0.9);  // surface above W
  SemanticGrid g2(workspace());
  g2.integrate(far, {{"mug", 0.9, m}}, 0.3);
  EXPECT_EQ(g2.labelled_count(), 0u);
}

// Paper Fig. 3: B_t from one side covers the visible part of the target; a view from the other side
// extends it toward the object's true extent.
TEST(SemanticGrid, BoundingBoxGrowsWhenTargetSeenFromSecondSide) {
  perception::register_builtin_detectors();
  auto oracle = perception::make_detector("oracle", DetectorConfig(), 0);
  test::AnalyticScene scene;
  scene.table = true;
  scene.table_z = 0.0;
  const test::AnalyticShape target = test::box({0.5, 0.0, 0.04}, {0.03, 0.06, 0.04}, "cereal");
  scene.shapes = {target, test::box({0.42, 0.0, 0.05}, {0.01, 0.1, 0.05}, "wall")};
  SemanticGrid g(workspace());
  const PinholeIntrinsics K;
  const Observation front = scene.render(K, hemisphere_view(kCenter, 0.45, M_PI, deg_to_rad(35)));
  g.integrate(front, oracle->detect(front, "cereal"), 0.3);
  const VoxelBox b1 = g.bounding_box("cereal");
  ASSERT_FALSE(b1.empty());
  const Observation back = scene.render(K, hemisphere_view(kCenter, 0.45, 0.0, deg_to_rad(35)));
  g.integrate(back, oracle->detect(back, "cereal"), 0.3);
  const VoxelBox b2 = g.bounding_box("cereal");
  EXPECT_GT(b2.count(), b1.count());
  EXPECT_TRUE(b2.contains(b1.lo) && b2.contains(b1.hi));
  // After both sides the box spans the target's x extent [0.47, 0.53] within a voxel.
  const Aabb world = workspace().box_bounds(b2);
  EXPECT_NEAR(world.min.x(), 0.47, 0.0076);
  EXPECT_NEAR(world.max.x(), 0.53, 0.0076);
  EXPECT_GT(workspace().box_bounds(b1).min.x(), 0.47 - 0.0076);
  EXPECT_LT(workspace().box_bounds(b1).max.x(), world.max.x());
  // Every labelled voxel lies on the target (within a voxel of its surface).
  for (std::size_t i = 0; i < g.labels().size(); ++i)
    if (g.labels()[i] != 0) {
      EXPECT_LT(std::abs(target.signed_distance(workspace().voxel_center(workspace().unlinear(i)))),
                0.0075);
    }
}

TEST(SemanticGrid, RejectsMismatchedMaskAndBadConfidence) {
  SemanticGrid g(workspace());
  const Observation obs = flat_frame();
  EXPECT_THROW(g.integrate(obs, {{"mug", 0.9, Mask(320, 240, 1)}}, 0.3), InputError);
  EXPECT_THROW(g.integrate(obs, {{"mug", 1.5, rect_mask(obs, 0, 0, 10, 10)}}, 0.3), InputError);
  // Rejected detections are not checked further: nothing to integrate.
  EXPECT_NO_THROW(g.integrate(obs, {{"mug", 0.1, Mask(320, 240, 1)}}, 0.3));
  EXPECT_THROW(SemanticGrid(workspace(), 0.0), InputError);
}

TEST(SemanticGrid, ClassRegistryIsOneBased) {
  SemanticGrid g(workspace());
  EXPECT_EQ(g.find_label("mug"), 0);
  EXPECT_EQ(g.label_of("mug"), 1);
  EXPECT_EQ(g.label_of("bowl"), 2);
  EXPECT_EQ(g.label_of("mug"), 1);
  EXPECT_EQ(g.classes(), (std::vector<std::string>{"mug", "bowl"}));
  EXPECT_EQ(g.label(VoxelIndex(-1, 0, 0)), 0);
}

TEST(SemanticGrid, ExportsRoundTrip) {
  SemanticGrid g(workspace());
  const Observation obs = flat_frame();
  g.integrate(obs, {{"mug", 0.7, rect_mask(obs, 300, 220, 340, 260)}}, 0.3);
  const std::string prefix =
      (std::filesystem::temp_directory_path() / "nbvgrasp_semantic").string();
  g.write_npy(prefix);
  std::vector<std::size_t> shape;
  EXPECT_EQ(read_npy<std::int32_t>(prefix + "_labels.npy", &shape), g.labels());
  EXPECT_EQ(shape, (std::vector<std::size_t>{40, 40, 40}));
  EXPECT_EQ(read_npy<float>(prefix + "_confidence.npy", &shape), g.confidences());
  g.write_ply(prefix + ".ply");
  // Header + 15 bytes (3 floats + 3 colours) per labelled voxel.
  EXPECT_GT(std::filesystem::file_size(prefix + ".ply"), g.labelled_count() * 15);
  EXPECT_THROW(g.write_ply("/nonexistent_dir/s.ply"), InputError);
  g.reset();
  EXPECT_EQ(g.labelled_count(), 0u);
  EXPECT_TRUE(g.bounding_box().empty());
}

}  // namespace
}  // namespace nbvgrasp
