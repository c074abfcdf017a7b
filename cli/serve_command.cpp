#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "commands.hpp"
#include "config_options.hpp"
#include "nbvgrasp/calib/calibration_io.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/replay/pipeline.hpp"
#include "nbvgrasp/replay/recording.hpp"
#include "nbvgrasp/replay/serve.hpp"
#include "replay_options.hpp"

namespace nbvgrasp::cli {

namespace {

struct ServeCliOptions {
  ConfigOptions config;
  std::string target;
  std::string camera_info;
  std::string meta;
  std::string camera_calibration;
  std::string policy;
  std::string candidates;
  std::string classes;
  std::string socket;
  std::string out;
  std::string base_dir;
  double depth_scale = 1000.0;
  std::uint64_t seed = 0;
  bool timing = false;
};

void run_serve_command(const ServeCliOptions& o, const GlobalOptions& g) {
  // A meta.json (a recording's, or one written for the robot) carries intrinsics, target,
  // candidates and config in one file; flags override it.
  replay::Sequence seq;
  seq.dir = o.meta.empty() ? "serve" : o.meta;
  seq.meta.candidate_source = replay::CandidateSource::kSampleIk;
  if (!o.meta.empty()) {
    std::ifstream in(o.meta);
    if (!in) throw InputError(o.meta + ": cannot open");
    std::stringstream text;
    text << in.rdbuf();
    seq.meta = replay::parse_meta(text.str(), o.meta,
                                  std::filesystem::path(o.meta).parent_path().string());
  }
  apply_camera_info(o.camera_info, &seq.meta);
  if (!seq.meta.has_camera)
    throw InputError(
        "serve needs the depth camera's intrinsics: --camera-info camera_info.yaml (or --meta "
        "meta.json)");
  const Config config = session_config(o.config, seq.meta, o.policy, g);
  replay::ServeOptions options;
  options.setup =
      replay::setup_for(seq, config, o.target, parse_candidate_source(o.candidates), g.data_dir,
                        o.meta.empty() ? std::optional<std::uint64_t>(o.seed) : std::nullopt);
  options.setup.timing = o.timing;
  options.intrinsics = seq.meta.camera.intrinsics;
  options.depth_scale = o.depth_scale;
  options.T_flange_camera = seq.meta.T_flange_camera;
  if (!o.camera_calibration.empty())
    options.T_flange_camera = calib::load_camera_calibration(o.camera_calibration).T_flange_camera;
  std::stringstream classes(o.classes);
  for (std::string c; std::getline(classes, c, ',');)
    if (!c.empty()) options.extra_classes.push_back(c);
  options.base_dir = o.base_dir;
  options.out_dir = o.out;
  replay::ServeSession session(options);
  if (!g.json)
    std::cerr << "serve: target '" << options.setup.target_class << "', policy "
              << options.setup.config.planner.policy << ", " << options.setup.candidates.size()
              << " candidate views, camera " << options.intrinsics.width << " x "
              << options.intrinsics.height << "; one JSON message per line\n";
  if (!o.socket.empty()) {
    replay::serve_unix_socket(session, o.socket, g.json ? nullptr : &std::cerr);
  } else {
    replay::serve_stream(session, std::cin, std::cout);
  }
  if (!g.json)
    std::cerr << "serve: " << session.lines() << " lines, " << session.errors() << " errors, "
              << session.session().frames() << " frames fused\n";
}

}  // namespace

void register_serve_command(CLI::App& app, const GlobalOptions& global) {
  auto opts = std::make_shared<ServeCliOptions>();
  CLI::App* cmd = app.add_subcommand("serve",
                                     "Run the planner as a service: JSON lines with frames in, "
                                     "next-best views and grasps out (docs/REPLAY.md)");
  opts->config.add(cmd);
  cmd->add_option("--target", opts->target, "Target class (text prompt)");
  add_camera_info_option(cmd, &opts->camera_info,
                         "Depth camera intrinsics (ROS camera_info style YAML)");
  cmd->add_option("--meta", opts->meta,
                  "A recording's meta.json: intrinsics, target, candidates, config")
      ->check(CLI::ExistingFile);
  add_camera_calibration_option(
      cmd, &opts->camera_calibration,
      "calib.yaml from `nbvgrasp calibrate`: T_flange_camera for messages with flange poses");
  add_policy_option(cmd, &opts->policy);
  cmd->add_option("--seed", opts->seed, "Planner seed (random policy)")->capture_default_str();
  cmd->add_option(
      "--candidates", opts->candidates,
      "Candidate views: sample-ik (Panda-reachable, default), sample-all, list (from --meta)");
  cmd->add_option("--classes", opts->classes,
                  "Comma-separated detection classes the client may send besides the target");
  cmd->add_option("--depth-scale", opts->depth_scale,
                  "Units per metre of 16-bit depth PNGs (1000 = mm)")
      ->capture_default_str();
  cmd->add_option("--socket", opts->socket, "Listen on this UNIX socket instead of stdin/stdout");
  cmd->add_option("--base-dir", opts->base_dir,
                  "Folder that relative image paths in messages are relative to");
  cmd->add_option("--out", opts->out,
                  "Write the map pictures (PLY, NPY, strip.png) here at the end");
  cmd->add_flag("--timing", opts->timing, "Add wall-clock milliseconds to every reply");
  cmd->callback([opts, &global] { run_serve_command(*opts, global); });
}

}  // namespace nbvgrasp::cli
