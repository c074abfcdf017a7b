#pragma once

// What `replay` and `serve` share: the options that set up a planner session on recorded or live
// frames (registered in each command's own order and help text) and their handling.

#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "config_options.hpp"
#include "nbvgrasp/calib/recording.hpp"
#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/replay/recording.hpp"

namespace nbvgrasp::cli {

/// --candidates list|sample-ik|sample-all of replay and serve ("" = the recording's own source).
inline std::optional<replay::CandidateSource> parse_candidate_source(const std::string& text) {
  if (text.empty()) return std::nullopt;
  if (text == "list") return replay::CandidateSource::kList;
  if (text == "sample-ik") return replay::CandidateSource::kSampleIk;
  if (text == "sample-all") return replay::CandidateSource::kSampleAll;
  throw InputError("--candidates " + text + ": expected list, sample-ik or sample-all");
}

/// --camera-info FILE (ROS camera_info style intrinsics YAML).
inline void add_camera_info_option(CLI::App* cmd, std::string* path, const std::string& help) {
  cmd->add_option("--camera-info", *path, help)->check(CLI::ExistingFile);
}

/// --camera-calibration FILE (calib.yaml of `nbvgrasp calibrate`).
inline void add_camera_calibration_option(CLI::App* cmd, std::string* path,
                                          const std::string& help) {
  cmd->add_option("--camera-calibration", *path, help)->check(CLI::ExistingFile);
}

/// --policy NAME over the config's planner.policy.
inline void add_policy_option(CLI::App* cmd, std::string* policy) {
  cmd->add_option("--policy", *policy, "View policy; default planner.policy of the config");
}

/// --camera-info: the given intrinsics replace the recording's; the planner needs rectified depth.
inline void apply_camera_info(const std::string& path, replay::RecordingMeta* meta) {
  if (path.empty()) return;
  meta->camera = calib::load_camera_yaml(path);
  if (meta->camera.has_distortion())
    throw InputError(path + ": non-zero distortion; the planner needs rectified depth images");
  meta->has_camera = true;
}

/// The session's config: --config/--set, else the recording's own config (a recorded trial
/// replays with its parameters); --policy over planner.policy.
inline Config session_config(const ConfigOptions& options, const replay::RecordingMeta& meta,
                             const std::string& policy, const GlobalOptions& g) {
  ConfigOptions config_options = options;
  if (config_options.file.empty() && !meta.config_path.empty())
    config_options.file = meta.config_path;
  Config config = config_options.load(g);
  if (!policy.empty()) config.planner.policy = policy;
  return config;
}

}  // namespace nbvgrasp::cli
