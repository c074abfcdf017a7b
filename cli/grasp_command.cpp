#include <iostream>
#include <memory>
#include <sstream>

#include "commands.hpp"
#include "config_options.hpp"
#include "nbvgrasp/backends/register_backends.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/physics/grasp_executor.hpp"
#include "nbvgrasp/physics/physics_backend.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::cli {
namespace {

struct GraspOptions {
  std::string scene;
  std::string grasp;
  std::string backend;  // empty: physics.backend
  std::string start = "ready";
  int target = -1;  // -1: the scene's target
  ConfigOptions config;
};

std::vector<double> parse_numbers(const std::string& text, const std::string& what) {
  std::vector<double> v;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    try {
      std::size_t used = 0;
      const double x = std::stod(item, &used);
      if (used != item.size() || !std::isfinite(x)) throw std::invalid_argument(item);
      v.push_back(x);
    } catch (const std::exception&) {
      throw InputError(what + ": '" + item + "' is not a finite number");
    }
  }
  return v;
}

void run_grasp(const GraspOptions& o, const GlobalOptions& g) {
  backends::register_builtin_backends();
  const Config config = o.config.load(g);
  const ObjectCatalog catalog = ObjectCatalog::load(g.data_dir + "/objects/catalog.json");
  const robot::PandaModel model = robot::PandaModel::load_default();
  const sim::Scene scene = sim::load_scene(o.scene, catalog);

  const std::vector<double> gv = parse_numbers(o.grasp, "--grasp");
  if (gv.size() != 8)
    throw InputError("--grasp: expected x,y,z,qx,qy,qz,qw,width (8 numbers), got " +
                     std::to_string(gv.size()));
  const Pose T_grasp = pose_from_xyz_quat(Eigen::Vector3d(gv[0], gv[1], gv[2]),
                                          Eigen::Vector4d(gv[3], gv[4], gv[5], gv[6]), "--grasp");
  const int target = o.target >= 0 ? o.target : scene.target_index;
  if (target < 0 || target >= static_cast<int>(scene.objects.size()))
    throw InputError(o.scene + ": no target: the scene has no target_index; give --target");

  robot::Joints q0;
  if (o.start == "ready")
    q0 = model.ready();
  else if (o.start == "active_grasp")
    q0 = model.active_grasp_start();
  else {
    const auto v = parse_numbers(o.start, "--start");
    if (v.size() != 7) throw InputError("--start: expected ready, active_grasp or 7 joint angles");
    for (int i = 0; i < 7; ++i) q0[i] = v[i];
  }

  sim::BackendSetup setup;
  setup.scene = &scene;
  setup.catalog = &catalog;
  setup.robot = &model;
  setup.physics = config.physics;
  setup.initial_joints = q0;
  auto backend = sim::make_backend(o.backend.empty() ? config.physics.backend : o.backend, setup);
  const sim::GraspExecutor executor(model, config.execution);
  const sim::GraspOutcome outcome = executor.execute(*backend, T_grasp, gv[7], target);
  std::cout << sim::grasp_outcome_to_json(outcome) << "\n";
  if (!g.json) std::cerr << to_string(outcome.type) << ": " << outcome.message << "\n";
}

}  // namespace

void register_grasp_command(CLI::App& app, const GlobalOptions& global) {
  auto opts = std::make_shared<GraspOptions>();
  CLI::App* cmd = app.add_subcommand(
      "grasp", "Execute one grasp on a scene in the physics engine; prints the outcome as JSON");
  cmd->add_option("--scene", opts->scene, "Scene JSON")->required()->check(CLI::ExistingFile);
  cmd->add_option("--grasp", opts->grasp,
                  "Grasp frame (VGN: z approach, y closing, origin between the pads) and width: "
                  "x,y,z,qx,qy,qz,qw,width")
      ->required();
  cmd->add_option("--backend", opts->backend, "Physics engine (default: physics.backend)");
  cmd->add_option("--target", opts->target,
                  "Object index that should be grasped (default: the scene's target)");
  cmd->add_option("--start", opts->start, "Arm start: ready, active_grasp or q1,...,q7")
      ->capture_default_str();
  opts->config.add(cmd);
  cmd->callback([opts, &global] { run_grasp(*opts, global); });
}

}  // namespace nbvgrasp::cli
