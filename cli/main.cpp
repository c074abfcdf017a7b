#include <cstdio>
#include <exception>
#include <iostream>

#include "commands.hpp"
#include "nbvgrasp/core/object_catalog.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "nbvgrasp: semantic-aware next-best-view active grasping (simulation, calibration, "
      "evaluation)"};
  app.require_subcommand(1);
  // Global flags are accepted after the subcommand too (`nbvgrasp trial ... --json`): a subcommand
  // hands options it does not know to the app.
  app.fallthrough();
  nbvgrasp::cli::GlobalOptions global;
  global.data_dir = nbvgrasp::default_data_dir();
  app.add_flag("--json", global.json, "Quiet, machine-readable output");
  app.add_option("--data", global.data_dir, "Data directory (objects, robots, configs)")
      ->capture_default_str();

  nbvgrasp::cli::register_objects_command(app, global);
  nbvgrasp::cli::register_trial_command(app, global);
  nbvgrasp::cli::register_render_command(app, global);
  nbvgrasp::cli::register_eval_command(app, global);
#ifdef NBVGRASP_WITH_CALIB
  nbvgrasp::cli::register_calibrate_command(app, global);
#endif
  nbvgrasp::cli::register_experiment_command(app, global);
  nbvgrasp::cli::register_report_command(app, global);
  nbvgrasp::cli::register_scene_command(app, global);
  nbvgrasp::cli::register_grasp_command(app, global);
  nbvgrasp::cli::register_compare_backends_command(app, global);
  nbvgrasp::cli::register_replay_command(app, global);
  nbvgrasp::cli::register_serve_command(app, global);
  nbvgrasp::cli::register_graspability_command(app, global);
  nbvgrasp::cli::register_grasp_data_command(app, global);
  nbvgrasp::cli::register_grasp_model_command(app, global);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    // Errors thrown by a subcommand's callback: one line on stderr, non-zero exit.
    std::cerr << "nbvgrasp: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
