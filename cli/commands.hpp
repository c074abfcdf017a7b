#pragma once

#include <CLI/CLI.hpp>

namespace nbvgrasp::cli {

/// Options every subcommand shares.
struct GlobalOptions {
  bool json = false;  ///< quiet, machine-readable output
  std::string data_dir;
};

// One function per subcommand, each in its own file; main() calls them in order.
void register_objects_command(CLI::App& app, const GlobalOptions& global);
void register_trial_command(CLI::App& app, const GlobalOptions& global);
void register_render_command(CLI::App& app, const GlobalOptions& global);
void register_eval_command(CLI::App& app, const GlobalOptions& global);
void register_calibrate_command(CLI::App& app, const GlobalOptions& global);
void register_experiment_command(CLI::App& app, const GlobalOptions& global);
void register_report_command(CLI::App& app, const GlobalOptions& global);
void register_scene_command(CLI::App& app, const GlobalOptions& global);
void register_grasp_command(CLI::App& app, const GlobalOptions& global);
void register_compare_backends_command(CLI::App& app, const GlobalOptions& global);
void register_replay_command(CLI::App& app, const GlobalOptions& global);
void register_serve_command(CLI::App& app, const GlobalOptions& global);
void register_graspability_command(CLI::App& app, const GlobalOptions& global);
void register_grasp_data_command(CLI::App& app, const GlobalOptions& global);
void register_grasp_model_command(CLI::App& app, const GlobalOptions& global);

}  // namespace nbvgrasp::cli
