#include <iostream>
#include <memory>

#include "commands.hpp"
#include "config_options.hpp"
#include "nbvgrasp/calib/calibration_io.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/replay/recording.hpp"
#include "nbvgrasp/replay/session.hpp"
#include "replay_options.hpp"

namespace nbvgrasp::cli {

namespace {

struct ReplayCliOptions {
  ConfigOptions config;
  std::string dir;
  std::string target;
  std::string camera_calibration;
  std::string camera_info;
  std::string out;
  std::string policy;
  std::string candidates;
  std::string base_from_recording;
  std::string pose_frame = "camera";
  double tick_period = 1.0;
  std::optional<std::uint64_t> seed;
  bool timing = false;
};

void run_replay_command(const ReplayCliOptions& o, const GlobalOptions& g) {
  replay::ReadOptions read;
  if (o.pose_frame == "flange")
    read.tum_pose_frame = replay::PoseFrame::kFlange;
  else if (o.pose_frame != "camera")
    throw InputError("--pose-frame " + o.pose_frame + ": expected camera or flange");
  read.tum_tick_period = o.tick_period;
  replay::Sequence seq = replay::load_sequence(o.dir, read);
  apply_camera_info(o.camera_info, &seq.meta);
  if (!o.base_from_recording.empty())
    seq.meta.T_base_recording = parse_pose(o.base_from_recording, "--base-from-recording");
  std::optional<Pose> hand_eye;
  if (!o.camera_calibration.empty())
    hand_eye = calib::load_camera_calibration(o.camera_calibration).T_flange_camera;
  const Config config = session_config(o.config, seq.meta, o.policy, g);
  const replay::SessionSetup setup = replay::setup_for(
      seq, config, o.target, parse_candidate_source(o.candidates), g.data_dir, o.seed);
  if (!g.json) {
    std::cerr << "replay: " << seq.dir << " (" << seq.layout << " layout), " << seq.frames.size()
              << " frames, target '" << setup.target_class << "', policy "
              << setup.config.planner.policy << ", " << setup.candidates.size()
              << " candidate views\n";
    for (const auto& n : seq.notes) std::cerr << "replay: note: " << n << "\n";
  }
  replay::ReplayOptions options;
  options.T_flange_camera = hand_eye;
  options.out_dir = o.out;
  options.timing = o.timing;
  replay::SessionSetup s = setup;
  s.timing = o.timing;
  const replay::ReplaySummary summary = replay::run_replay(seq, s, options, std::cout);
  if (!g.json) {
    std::cerr << "replay: " << summary.frames << " frames, " << summary.ticks << " ticks in "
              << summary.seconds << " s ("
              << (summary.seconds > 0 ? summary.frames / summary.seconds : 0.0)
              << " frames/s); last decision: " << summary.last_decision << "\n";
    if (!o.out.empty())
      std::cerr << "replay: wrote " << o.out << "/replay.jsonl and the map pictures\n";
  }
}

}  // namespace

void register_replay_command(CLI::App& app, const GlobalOptions& global) {
  auto opts = std::make_shared<ReplayCliOptions>();
  CLI::App* cmd = app.add_subcommand("replay",
                                     "Run the planner on a recorded RGB-D sequence (project "
                                     "recording layout or TUM RGB-D; docs/REPLAY.md)");
  opts->config.add(cmd);
  cmd->add_option("dir", opts->dir,
                  "Recording folder (meta.json + frames.jsonl, or a TUM sequence)")
      ->required()
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--target", opts->target, "Target class (text prompt); default: the recording's");
  add_camera_calibration_option(
      cmd, &opts->camera_calibration,
      "calib.yaml from `nbvgrasp calibrate`: T_flange_camera for flange poses");
  add_camera_info_option(cmd, &opts->camera_info,
                         "Intrinsics YAML (ROS camera_info style); default: the recording's");
  cmd->add_option("--out", opts->out,
                  "Folder for replay.jsonl and the map pictures (PLY, NPY, strip.png)");
  add_policy_option(cmd, &opts->policy);
  cmd->add_option("--seed", opts->seed, "Planner seed (random policy); default: the recording's");
  cmd->add_option(
      "--candidates", opts->candidates,
      "Candidate views: list (the recording's), sample-ik (Panda-reachable), sample-all");
  cmd->add_option(
      "--base-from-recording", opts->base_from_recording,
      "T_base_recording as x,y,z,qx,qy,qz,qw: maps the recorded poses into the robot base frame");
  cmd->add_option("--pose-frame", opts->pose_frame,
                  "TUM trajectory poses are of the camera or the flange")
      ->capture_default_str();
  cmd->add_option("--tick-period", opts->tick_period,
                  "TUM: seconds between policy ticks (0 = every frame is a tick)")
      ->capture_default_str();
  cmd->add_flag("--timing", opts->timing,
                "Add wall-clock milliseconds to every line (output no longer deterministic)");
  cmd->callback([opts, &global] { run_replay_command(*opts, global); });
}

}  // namespace nbvgrasp::cli
