// `nbvgrasp render` run the way a user does on the shipped scenes.
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"
#include "nbvgrasp/sim/image_io.hpp"
#include "nbvgrasp/sim/rgbd_renderer.hpp"

namespace nbvgrasp {
namespace {

const std::string kData = NBVGRASP_TEST_DATA_DIR;

std::string out_dir(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("nbvgrasp_render_cli_" + name);
  std::filesystem::remove_all(dir);
  return dir.string();
}

// The JSON object on the last line of the output.
nlohmann::json last_json_line(const std::string& output) {
  std::istringstream in(output);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty() && line[0] == '{') last = line;
  return nlohmann::json::parse(last);
}

TEST(RenderCli, WritesImagesAndCameraForTheInitialView) {
  const std::string dir = out_dir("initial");
  const test::CommandResult r =
      test::run_cli("--json render --scene " + kData +
                    "/scenes/occluded_soup_can.json --view initial --out " + dir);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const DepthImage depth = sim::read_depth_png_mm(dir + "/depth.png");
  const InstanceImage instance = sim::read_instance_png(dir + "/instance.png");
  const RgbImage rgb = sim::read_rgb_png(dir + "/rgb.png");
  EXPECT_EQ(depth.width, 640);
  EXPECT_EQ(depth.height, 480);
  EXPECT_EQ(instance.width, 640);
  EXPECT_EQ(rgb.height, 480);
  // The reported target pixel count is the one in instance.png, and the target is mostly hidden.
  const nlohmann::json j = last_json_line(r.output);
  std::size_t target = 0;
  for (const auto l : instance.data) target += l == sim::object_label(1);
  EXPECT_EQ(j.at("target_pixels").get<std::size_t>(), target);
  EXPECT_GT(target, 0u);
  EXPECT_LT(target, 1000u);
  std::ifstream yaml(dir + "/camera.yaml");
  const std::string text((std::istreambuf_iterator<char>(yaml)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("camera_matrix:"), std::string::npos);
  EXPECT_NE(text.find("T_world_camera:"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(RenderCli, SameInputsGiveSameBytesWithNoise) {
  std::string bytes[2];
  for (int k = 0; k < 2; ++k) {
    const std::string dir = out_dir("noise" + std::to_string(k));
    const test::CommandResult r =
        test::run_cli("render --scene " + kData +
                      "/scenes/simple_three.json --view top --noise dex --seed 3 --out " + dir);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    std::ifstream in(dir + "/depth.png", std::ios::binary);
    bytes[k].assign((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::filesystem::remove_all(dir);
  }
  EXPECT_FALSE(bytes[0].empty());
  EXPECT_EQ(bytes[0], bytes[1]);
}

TEST(RenderCli, ExplicitPoseView) {
  const std::string dir = out_dir("pose");
  // 0.5 m straight above the workspace centre, optical axis down (x right = world x, y down = world
  // -y).
  const test::CommandResult r =
      test::run_cli("--json render --scene " + kData +
                    "/scenes/simple_three.json --view 0.5,0,0.6,1,0,0,0 --out " + dir);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const DepthImage depth = sim::read_depth_png_mm(dir + "/depth.png");
  // Table at z = 0 seen from 0.6 m, at a pixel whose ray meets the table at (0.5, 0.275), clear of
  // objects.
  EXPECT_NEAR(depth.at(320, 60), 0.6f, 0.0011f);
  std::filesystem::remove_all(dir);
}

TEST(RenderCli, BadViewIsOneLineError) {
  const test::CommandResult r =
      test::run_cli("render --scene " + kData + "/scenes/simple_three.json --view side --out " +
                    out_dir("bad_view"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("nbvgrasp: error: --view: expected initial, top or x,y,z,qx,qy,qz,qw"),
            std::string::npos)
      << r.output;
}

TEST(RenderCli, UnknownNoiseModelListsModels) {
  const test::CommandResult r =
      test::run_cli("render --scene " + kData + "/scenes/simple_three.json --noise kinect --out " +
                    out_dir("bad_noise"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("none, dex, stereo"), std::string::npos) << r.output;
}

TEST(RenderCli, BadSceneFileNamesTheFileAndField) {
  const std::string path =
      (std::filesystem::temp_directory_path() / "nbvgrasp_bad_scene.json").string();
  {
    std::ofstream out(path);
    out << R"({"objects": [{"id": "999_spoon", "pose": {"position": [0.5, 0, 0.1], "quaternion": [0, 0, 0, 1]}}]})";
  }
  const test::CommandResult r =
      test::run_cli("render --scene " + path + " --out " + out_dir("bad_scene"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find(path + ": objects[0].id: unknown object id '999_spoon'"),
            std::string::npos)
      << r.output;
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace nbvgrasp
