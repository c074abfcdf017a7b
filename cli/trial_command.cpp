#include <fstream>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "config_options.hpp"
#include "nbvgrasp/backends/register_backends.hpp"
#include "nbvgrasp/calib/calibration_io.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/loop/trial.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::cli {
namespace {

struct TrialCliOptions {
  ConfigOptions config;
  std::string backend;
  std::string policy;
  std::uint64_t seed = 0;
  std::string scene;
  std::string record;
  std::string camera_calibration;
  std::string out;
  bool metrics = false;
};

void run_trial_command(const TrialCliOptions& o, const GlobalOptions& g) {
  Config config = o.config.load(g);
  if (!o.backend.empty()) config.physics.backend = o.backend;
  if (!o.policy.empty()) config.planner.policy = o.policy;
  config.validate();
  backends::register_builtin_backends();
  const ObjectCatalog catalog = ObjectCatalog::load(g.data_dir + "/objects/catalog.json");
  const std::string scene_path =
      o.scene.empty() ? g.data_dir + "/scenes/occluded_soup_can.json" : o.scene;
  const sim::Scene scene = sim::load_scene(scene_path, catalog);
  const robot::PandaModel robot(robot::load_robot_description(g.data_dir + "/robots/panda.yaml"));
  loop::TrialOptions options;
  options.seed = o.seed;
  options.record_dir = o.record;
  options.metrics = o.metrics;
  if (!o.camera_calibration.empty())
    options.believed_T_flange_camera =
        calib::load_camera_calibration(o.camera_calibration).T_flange_camera;
  if (!g.json)
    std::cerr << "trial: scene " << scene.name << ", target '" << scene.target_class << "', policy "
              << config.planner.policy << ", backend " << config.physics.backend << ", seed "
              << o.seed << "\n";
  // Opened before the trial so an unwritable path fails at once, not after a minute of simulation.
  std::ofstream out;
  if (!o.out.empty()) {
    out.open(o.out, std::ios::app);
    if (!out)
      throw InputError(o.out +
                       ": cannot open for appending (does the folder exist and is it writable?)");
  }
  const loop::TrialResult result = loop::run_trial(scene, catalog, robot, config, options);
  const std::string line = loop::trial_result_to_json(result);
  if (out.is_open()) {
    out << line << "\n" << std::flush;
    if (!out) throw InputError(o.out + ": write failed (disk full?)");
  }
  if (g.json) {
    std::cout << line << "\n";
  } else {
    std::cout << "outcome: " << loop::to_string(result.outcome) << " (" << result.outcome_type
              << ")" << (result.message.empty() ? "" : ": " + result.message) << "\n"
              << "views: " << result.views << ", search time " << result.search_time()
              << " s (robot " << result.robot_time << " s + compute " << result.compute_time
              << " s)\n";
    if (result.grasp_executed)
      std::cout << "grasp: quality " << result.grasp_quality << ", width " << result.grasp_width
                << " m\n";
    if (!o.record.empty()) std::cout << "recorded to " << o.record << "\n";
  }
}

}  // namespace

void register_trial_command(CLI::App& app, const GlobalOptions& global) {
  auto opts = std::make_shared<TrialCliOptions>();
  CLI::App* cmd =
      app.add_subcommand("trial", "Run one closed-loop active grasping trial in simulation");
  opts->config.add(cmd);
  cmd->add_option("--backend", opts->backend,
                  "Physics engine (ode, simbody); default physics.backend");
  cmd->add_option(
      "--policy", opts->policy,
      "View policy (initial, top, random, geometric-bbox, semantic); default planner.policy");
  cmd->add_option("--seed", opts->seed, "Trial seed (detector, noise, random policy)")
      ->capture_default_str();
  cmd->add_option("--scene", opts->scene,
                  "Scene JSON (default: <data>/scenes/occluded_soup_can.json)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--record", opts->record,
                  "Write per-view images, a strip and PLY files of the map here");
  cmd->add_option("--camera-calibration", opts->camera_calibration,
                  "calib.yaml from `nbvgrasp calibrate`: the extrinsic the planner believes")
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", opts->out, "Append the JSON record to this file");
  cmd->add_flag("--metrics", opts->metrics,
                "Evaluate the map after every view against mesh ground truth (coverage, semantic "
                "precision/recall)");
  cmd->callback([opts, &global] { run_trial_command(*opts, global); });
}

}  // namespace nbvgrasp::cli
