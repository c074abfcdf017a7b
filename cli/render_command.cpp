#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "config_options.hpp"
#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/core/rng.hpp"
#include "nbvgrasp/sim/depth_noise.hpp"
#include "nbvgrasp/sim/image_io.hpp"
#include "nbvgrasp/sim/rgbd_renderer.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::cli {
namespace {

struct RenderOptions {
  std::string scene;
  std::string view = "initial";
  std::string out;
  ConfigOptions config;
  std::string catalog;
  std::string noise;  // empty: camera.depth_noise of the config
  std::uint64_t seed = 0;
  bool seed_given = false;
};

std::string num(double x) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.17g", x);
  return buf;
}

Pose resolve_view(const std::string& view, const Config& config) {
  const Eigen::Vector3d c = config.workspace.center();
  const double r = config.planner.hemisphere_radius;
  if (view == "initial")
    return hemisphere_view(c, r, deg_to_rad(config.planner.initial_azimuth_deg),
                           deg_to_rad(config.planner.initial_elevation_deg));
  if (view == "top")
    return hemisphere_view(c, r, deg_to_rad(config.planner.initial_azimuth_deg), deg_to_rad(90.0));
  if (view.find(',') == std::string::npos)
    throw InputError("--view: expected initial, top or x,y,z,qx,qy,qz,qw (T_world_camera), got '" +
                     view + "'");
  return parse_pose(view, "--view");
}

std::string camera_yaml(const sim::RgbdFrame& frame, double near, double far,
                        const std::string& noise, std::uint64_t seed, const std::string& scene,
                        const std::string& view) {
  const PinholeIntrinsics& K = frame.intrinsics;
  const Eigen::Vector3d p = frame.T_world_camera.translation();
  const Eigen::Vector4d q = quat_xyzw(frame.T_world_camera);
  std::ostringstream os;
  os << "# nbvgrasp render: intrinsics in ROS camera_info style; optical frame x right, y down, z "
        "forward;\n"
     << "# pixel centres at integer coordinates. T_world_camera maps camera coordinates into the "
        "world.\n"
     << "image_width: " << K.width << "\n"
     << "image_height: " << K.height << "\n"
     << "camera_name: nbvgrasp_render\n"
     << "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [" << num(K.fx) << ", 0, " << num(K.cx)
     << ", 0, " << num(K.fy) << ", " << num(K.cy) << ", 0, 0, 1]\n"
     << "distortion_model: plumb_bob\n"
     << "distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [0, 0, 0, 0, 0]\n"
     << "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]\n"
     << "projection_matrix:\n  rows: 3\n  cols: 4\n  data: [" << num(K.fx) << ", 0, " << num(K.cx)
     << ", 0, 0, " << num(K.fy) << ", " << num(K.cy) << ", 0, 0, 0, 1, 0]\n"
     << "T_world_camera:\n  position: [" << num(p.x()) << ", " << num(p.y()) << ", " << num(p.z())
     << "]\n"
     << "  quaternion: [" << num(q[0]) << ", " << num(q[1]) << ", " << num(q[2]) << ", "
     << num(q[3]) << "]  # x, y, z, w\n"
     << "depth_unit: 0.001  # depth.png stores millimetres; 0 = no return\n"
     << "near: " << num(near) << "\n"
     << "far: " << num(far) << "\n"
     << "depth_noise: " << noise << "\n"
     << "seed: " << seed << "\n"
     << "scene: \"" << scene << "\"\n"
     << "view: \"" << view << "\"\n";
  return os.str();
}

void run_render(const RenderOptions& o, const GlobalOptions& g) {
  Config config = o.config.load(g);
  config.validate();
  const std::string noise = o.noise.empty() ? config.camera.depth_noise : o.noise;
  sim::check_depth_noise_model(noise);
  const Pose T_world_camera = resolve_view(o.view, config);

  const ObjectCatalog catalog =
      ObjectCatalog::load(o.catalog.empty() ? g.data_dir + "/objects/catalog.json" : o.catalog);
  const sim::Scene scene = sim::load_scene(o.scene, catalog);
  const std::uint64_t seed = o.seed_given ? o.seed : scene.seed;

  const sim::RgbdRenderer renderer(scene, catalog);
  const auto& cam = config.camera;
  sim::RgbdFrame frame = renderer.render(T_world_camera, cam.intrinsics, cam.near, cam.far);
  // Label counts are of the noiseless render (noise only changes depth values and drops returns).
  std::vector<std::size_t> counts(2 + scene.objects.size(), 0);
  for (const std::uint16_t l : frame.instance.data)
    if (l < counts.size()) ++counts[l];
  Rng rng = make_rng(seed, "render-noise");
  sim::apply_depth_noise(frame.depth, noise, cam.intrinsics, rng);

  std::error_code ec;
  std::filesystem::create_directories(o.out, ec);
  if (ec) throw InputError(o.out + ": cannot create output directory: " + ec.message());
  sim::write_depth_png_mm(o.out + "/depth.png", frame.depth);
  sim::write_instance_png(o.out + "/instance.png", frame.instance);
  sim::write_rgb_png(o.out + "/rgb.png", frame.rgb);
  {
    const std::string path = o.out + "/camera.yaml";
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << camera_yaml(frame, cam.near, cam.far, noise, seed, o.scene, o.view);
    if (!out) throw InputError(path + ": cannot write");
  }

  const std::size_t target_pixels =
      scene.target_index >= 0 ? counts[sim::object_label(scene.target_index)] : 0;
  if (g.json) {
    nlohmann::json j;
    j["out"] = o.out;
    j["view"] = o.view;
    j["T_world_camera"] = format_pose(T_world_camera);
    j["noise"] = noise;
    j["seed"] = seed;
    j["background_pixels"] = counts[sim::kBackgroundLabel];
    j["table_pixels"] = counts[sim::kTableLabel];
    j["object_pixels"] = nlohmann::json::array();
    for (std::size_t i = 0; i < scene.objects.size(); ++i)
      j["object_pixels"].push_back(counts[sim::object_label(static_cast<int>(i))]);
    j["target_index"] = scene.target_index;
    j["target_pixels"] = target_pixels;
    std::cout << j.dump() << "\n";
  } else {
    std::cout << "wrote " << o.out << "/{depth.png, instance.png, rgb.png, camera.yaml} ("
              << cam.intrinsics.width << "x" << cam.intrinsics.height << ", noise " << noise
              << ")\n";
    for (std::size_t i = 0; i < scene.objects.size(); ++i)
      std::cout << "  label " << sim::object_label(static_cast<int>(i)) << "  "
                << scene.objects[i].id << ": " << counts[sim::object_label(static_cast<int>(i))]
                << " px" << (static_cast<int>(i) == scene.target_index ? "  (target)" : "") << "\n";
    std::cout << "  label 1  table: " << counts[sim::kTableLabel] << " px\n";
  }
}

}  // namespace

void register_render_command(CLI::App& app, const GlobalOptions& global) {
  auto opts = std::make_shared<RenderOptions>();
  CLI::App* render = app.add_subcommand("render",
                                        "Render depth (16-bit PNG, mm), instance labels, RGB and "
                                        "camera.yaml of a scene from one view");
  render->add_option("--scene", opts->scene, "Scene JSON file (docs/SCENES.md)")->required();
  render
      ->add_option("--view", opts->view,
                   "initial | top | x,y,z,qx,qy,qz,qw (T_world_camera, optical frame x right, y "
                   "down, z forward)")
      ->capture_default_str();
  render->add_option("--out", opts->out, "Output directory (created if missing)")->required();
  opts->config.add(render);
  render->add_option("--catalog", opts->catalog,
                     "catalog.json (default: <data>/objects/catalog.json)");
  render->add_option("--noise", opts->noise,
                     "Depth noise model: none | dex | stereo (default: camera.depth_noise)");
  CLI::Option* seed = render->add_option("--seed", opts->seed,
                                         "Seed of the depth noise (default: the scene's seed)");
  render->callback([opts, seed, &global] {
    opts->seed_given = seed->count() > 0;
    run_render(*opts, global);
  });
}

}  // namespace nbvgrasp::cli
