// Scene files: JSON round trip, deterministic bytes and the schema errors of docs/SCENES.md.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/sim/scene.hpp"
#include "test_shapes.hpp"

namespace nbvgrasp {
namespace {

using sim::Scene;
using sim::SceneObject;

// In-memory catalog: a 10 x 6 x 4 cm box ("box") and a sphere of radius 3 cm ("ball").
ObjectCatalog make_catalog() {
  ObjectCatalog catalog;
  ObjectInfo box;
  box.id = "box";
  box.class_name = "test box";
  box.mass = 0.2;
  box.bbox_min = Eigen::Vector3d(-0.05, -0.03, -0.02);
  box.bbox_max = -box.bbox_min;
  catalog.add(box);
  catalog.set_meshes("box", test::make_box(Eigen::Vector3d(0.1, 0.06, 0.04)),
                     test::make_box(Eigen::Vector3d(0.1, 0.06, 0.04)));
  ObjectInfo ball;
  ball.id = "ball";
  ball.class_name = "test ball";
  ball.mass = 0.1;
  ball.bbox_min = Eigen::Vector3d::Constant(-0.03);
  ball.bbox_max = Eigen::Vector3d::Constant(0.03);
  catalog.add(ball);
  catalog.set_meshes("ball", test::make_sphere(0.03, 8, 16), test::make_sphere(0.03, 8, 16));
  return catalog;
}

Pose pose(double x, double y, double z, double yaw = 0.0) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

Scene make_scene() {
  Scene s;
  s.name = "two objects";
  s.objects.push_back({"box", pose(0.45, -0.05, 0.02, 0.3)});
  Pose tilted = pose(0.55, 0.04, 0.05);
  tilted.linear() =
      Eigen::AngleAxisd(1.0 / 3.0, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  s.objects.push_back({"ball", tilted});
  s.target_index = 1;
  s.target_class = "test ball";
  s.occlusion = 0.8123456789012345;
  s.seed = 18446744073709551557ULL;  // above 2^63: must survive JSON
  return s;
}

// The error message of parsing `text`, or "" when it parses.
std::string error_of(const std::string& text) {
  const ObjectCatalog catalog = make_catalog();
  try {
    sim::scene_from_json(text, "scene.json", catalog);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

std::string one_object(const std::string& object_json, const std::string& extra = "") {
  return "{\"name\": \"t\"" + extra + ", \"objects\": [" + object_json + "]}";
}

const char* kGoodBox =
    R"({"id": "box", "pose": {"position": [0.5, 0, 0.02], "quaternion": [0, 0, 0, 1]}})";

TEST(SceneJson, RoundTripPreservesEveryField) {
  const ObjectCatalog catalog = make_catalog();
  const Scene s = make_scene();
  const Scene r = sim::scene_from_json(sim::scene_to_json(s), "mem", catalog);
  EXPECT_EQ(r.name, s.name);
  EXPECT_EQ(r.target_index, s.target_index);
  EXPECT_EQ(r.target_class, s.target_class);
  EXPECT_EQ(r.occlusion, s.occlusion);
  EXPECT_EQ(r.seed, s.seed);
  ASSERT_EQ(r.objects.size(), s.objects.size());
  for (std::size_t i = 0; i < s.objects.size(); ++i) {
    EXPECT_EQ(r.objects[i].id, s.objects[i].id);
    // Positions are written with round-trip precision: exact.
    EXPECT_EQ(r.objects[i].T_world_object.translation(), s.objects[i].T_world_object.translation());
    // Rotations go through a quaternion: equal to rounding.
    EXPECT_LT((r.objects[i].T_world_object.linear() - s.objects[i].T_world_object.linear()).norm(),
              1e-15);
  }
}

TEST(SceneJson, SameSceneGivesSameBytes) {
  EXPECT_EQ(sim::scene_to_json(make_scene()), sim::scene_to_json(make_scene()));
}

TEST(SceneJson, NumbersAreShortestRoundTrip) {
  Scene s;
  s.objects.push_back({"box", pose(0.1, 1.0 / 3.0, 0.02)});
  const std::string json = sim::scene_to_json(s);
  EXPECT_NE(json.find("[0.1, 0.3333333333333333, 0.02]"), std::string::npos) << json;
}

TEST(SceneJson, KeysInFixedOrder) {
  const std::string json = sim::scene_to_json(make_scene());
  const char* keys[] = {"\"format\"",       "\"name\"",      "\"seed\"",      "\"target_index\"",
                        "\"target_class\"", "\"occlusion\"", "\"objects\"",   "\"id\"",
                        "\"pose\"",         "\"position\"",  "\"quaternion\""};
  std::size_t at = 0;
  for (const char* k : keys) {
    const std::size_t next = json.find(k, at);
    ASSERT_NE(next, std::string::npos) << k << " missing or out of order in\n" << json;
    at = next;
  }
}

TEST(SceneJson, SaveWritesExactlyTheJson) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "nbvgrasp_scene_save_test.json").string();
  sim::save_scene(path, make_scene());
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(bytes, sim::scene_to_json(make_scene()));
  const ObjectCatalog catalog = make_catalog();
  EXPECT_EQ(sim::load_scene(path, catalog).objects.size(), 2u);
  std::filesystem::remove(path);
}

TEST(SceneJson, TargetClassFilledInFromCatalog) {
  const ObjectCatalog catalog = make_catalog();
  const Scene s =
      sim::scene_from_json(one_object(kGoodBox, ", \"target_index\": 0"), "t.json", catalog);
  EXPECT_EQ(s.target_class, "test box");
}

TEST(SceneJson, DefaultsWhenOptionalFieldsAbsent) {
  const ObjectCatalog catalog = make_catalog();
  const Scene s = sim::scene_from_json(one_object(kGoodBox), "t.json", catalog);
  EXPECT_EQ(s.target_index, -1);
  EXPECT_EQ(s.occlusion, -1.0);
  EXPECT_EQ(s.seed, 0u);
}

TEST(SceneErrors, MalformedJson) {
  const std::string e = error_of("{\"objects\": [");
  EXPECT_NE(e.find("scene.json: invalid JSON"), std::string::npos) << e;
}

TEST(SceneErrors, UnknownObjectIdNamesTheField) {
  const std::string e = error_of(
      R"({"objects": [)" + std::string(kGoodBox) +
      R"(, {"id": "spoon", "pose": {"position": [0.5, 0, 0.1], "quaternion": [0, 0, 0, 1]}}]})");
  EXPECT_NE(e.find("scene.json: objects[1].id: unknown object id 'spoon'"), std::string::npos) << e;
  EXPECT_NE(e.find("ball, box"), std::string::npos) << "should list the known ids: " << e;
}

TEST(SceneErrors, NonUnitQuaternion) {
  const std::string e = error_of(one_object(
      R"({"id": "box", "pose": {"position": [0.5, 0, 0.02], "quaternion": [0, 0, 0.1, 0.9]}})"));
  EXPECT_NE(e.find("scene.json: objects[0].pose.quaternion: norm"), std::string::npos) << e;
}

TEST(SceneErrors, QuaternionWithinToleranceIsNormalised) {
  const ObjectCatalog catalog = make_catalog();
  // 0.70710 has |q| - 1 = -1.3e-5, inside the documented 1e-4.
  const Scene s = sim::scene_from_json(
      one_object(
          R"({"id": "box", "pose": {"position": [0.5, 0, 0.02], "quaternion": [0, 0, 0.7071, 0.7071]}})"),
      "t.json", catalog);
  const Eigen::Matrix3d R = s.objects[0].T_world_object.linear();
  EXPECT_LT((R * R.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

TEST(SceneErrors, NaNPositionNamesTheComponent) {
  const std::string e = error_of(one_object(
      R"({"id": "box", "pose": {"position": [0.5, 0, NaN], "quaternion": [0, 0, 0, 1]}})"));
  EXPECT_NE(e.find("scene.json: objects[0].pose.position[2]"), std::string::npos) << e;
}

TEST(SceneErrors, InfinityInQuaternion) {
  const std::string e = error_of(one_object(
      R"({"id": "box", "pose": {"position": [0.5, 0, 0.02], "quaternion": [0, 0, Infinity, 1]}})"));
  EXPECT_NE(e.find("scene.json: objects[0].pose.quaternion[2]"), std::string::npos) << e;
}

TEST(SceneErrors, NaNInProgrammaticScene) {
  const ObjectCatalog catalog = make_catalog();
  Scene s = make_scene();
  s.objects[0].T_world_object.translation().x() = std::numeric_limits<double>::quiet_NaN();
  try {
    sim::validate_scene(s, catalog, "mem");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("mem: objects[0].pose"), std::string::npos) << e.what();
  }
}

TEST(SceneErrors, BelowTableBeyondTwoMillimetres) {
  // The box is 4 cm tall: its centre at z = 0.0175 puts the bottom 2.5 mm below the table.
  const std::string e = error_of(one_object(
      R"({"id": "box", "pose": {"position": [0.5, 0, 0.0175], "quaternion": [0, 0, 0, 1]}})"));
  EXPECT_NE(e.find("scene.json: objects[0].pose: object 'box' reaches z = -0.0025"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("below the table"), std::string::npos) << e;
}

TEST(SceneErrors, SlightlyBelowTableWithinToleranceIsAccepted) {
  // 1.5 mm below: within the 2 mm allowed for settled scenes.
  EXPECT_EQ(
      error_of(one_object(
          R"({"id": "box", "pose": {"position": [0.5, 0, 0.0185], "quaternion": [0, 0, 0, 1]}})")),
      "");
}

TEST(SceneErrors, BelowTableUsesThePosedMesh) {
  // Rotated 90 deg about x, the box's 6 cm side is vertical: z = 0.025 leaves its lowest corner at
  // -5 mm.
  const std::string e = error_of(one_object(
      R"({"id": "box", "pose": {"position": [0.5, 0, 0.025], "quaternion": [0.7071067811865476, 0, 0, 0.7071067811865476]}})"));
  EXPECT_NE(e.find("objects[0].pose: object 'box' reaches z = -0.005"), std::string::npos) << e;
}

TEST(SceneErrors, TargetIndexOutOfRange) {
  const std::string e = error_of(one_object(kGoodBox, ", \"target_index\": 1"));
  EXPECT_NE(e.find("scene.json: target_index: 1 is out of range"), std::string::npos) << e;
}

TEST(SceneErrors, TargetClassMismatch) {
  const std::string e =
      error_of(one_object(kGoodBox, ", \"target_index\": 0, \"target_class\": \"test ball\""));
  EXPECT_NE(e.find("scene.json: target_class: 'test ball' does not match the class 'test box'"),
            std::string::npos)
      << e;
}

TEST(SceneErrors, UnknownFieldIsRejected) {
  const std::string e = error_of(one_object(kGoodBox, ", \"targte_index\": 0"));
  EXPECT_NE(e.find("scene.json: unknown field 'targte_index'"), std::string::npos) << e;
}

TEST(SceneErrors, MissingPose) {
  const std::string e = error_of(one_object(R"({"id": "box"})"));
  EXPECT_NE(e.find("scene.json: objects[0]: missing field 'pose'"), std::string::npos) << e;
}

TEST(SceneErrors, WrongFormatString) {
  const std::string e = error_of(R"({"format": "other-1", "objects": []})");
  EXPECT_NE(e.find("scene.json: format"), std::string::npos) << e;
}

TEST(SceneErrors, MissingFileNamesThePath) {
  const ObjectCatalog catalog = make_catalog();
  try {
    sim::load_scene("/nonexistent/s.json", catalog);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/s.json"), std::string::npos) << e.what();
  }
}

TEST(SceneFiles, ShippedScenesLoadWithTheCatalog) {
  const std::string data = NBVGRASP_TEST_DATA_DIR;
  const ObjectCatalog catalog = ObjectCatalog::load(data + "/objects/catalog.json");
  for (const char* name : {"simple_three", "occluded_soup_can"}) {
    const Scene s = sim::load_scene(data + "/scenes/" + name + ".json", catalog);
    EXPECT_EQ(s.name, name);
    ASSERT_GE(s.target_index, 0) << name;
    EXPECT_EQ(s.target_class,
              catalog.get(s.objects[static_cast<std::size_t>(s.target_index)].id).class_name);
    for (const auto& o : s.objects) {
      // DESIGN.md workspace: x in [0.35, 0.65], y in [-0.15, 0.15].
      EXPECT_GE(o.T_world_object.translation().x(), 0.35) << name << " " << o.id;
      EXPECT_LE(o.T_world_object.translation().x(), 0.65) << name << " " << o.id;
      EXPECT_LE(std::abs(o.T_world_object.translation().y()), 0.15) << name << " " << o.id;
    }
  }
}

}  // namespace
}  // namespace nbvgrasp
