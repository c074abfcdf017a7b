#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "nbvgrasp/backends/register_backends.hpp"
#include "nbvgrasp/calib/calibration_io.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/experiment/experiment.hpp"
#include "nbvgrasp/robot/panda_model.hpp"

namespace nbvgrasp::cli {
namespace {

struct ExperimentCliOptions {
  std::string spec;
  std::string out;
  int jobs = 1;
  std::string shard = "1/1";
  long long limit = -1;
  bool fsync = false;
  bool list = false;
  std::string camera_calibration;
};

std::atomic<bool> g_stop{false};

// SIGINT (Ctrl-C) and SIGTERM (Slurm preemption, Kubernetes pod deletion) stop the run cleanly.
extern "C" void on_stop_signal(int sig) {
  // Only async-signal-safe calls here. A second signal kills at once (default action).
  g_stop.store(true);
  static const char msg[] =
      "\nnbvgrasp: interrupted: finishing the trials in flight, then stopping (Ctrl-C again to "
      "kill)\n";
  [[maybe_unused]] const ssize_t n = ::write(STDERR_FILENO, msg, sizeof msg - 1);
  std::signal(sig, SIG_DFL);
}

void set_stop_handlers(bool install) {
  for (int sig : {SIGINT, SIGTERM}) std::signal(sig, install ? on_stop_signal : SIG_DFL);
}

std::string duration_text(double s) {
  if (!(s >= 0) || s > 1e7) return "?";
  const long t = static_cast<long>(s + 0.5);
  char buf[32];
  if (t >= 3600)
    std::snprintf(buf, sizeof buf, "%ldh%02ldm", t / 3600, (t / 60) % 60);
  else if (t >= 60)
    std::snprintf(buf, sizeof buf, "%ldm%02lds", t / 60, t % 60);
  else
    std::snprintf(buf, sizeof buf, "%lds", t);
  return buf;
}

// One updating line on a terminal; one line per trial otherwise (batch logs, Slurm output files).
void print_progress(const experiment::ExperimentProgress& p, bool tty) {
  const double eta = p.done ? p.elapsed_s / p.done * (p.total - p.done) : -1.0;
  constexpr int kWidth = 24;
  const int filled = p.total ? static_cast<int>(kWidth * p.done / p.total) : kWidth;
  std::ostringstream line;
  line << "[" << std::string(filled, '#') << std::string(kWidth - filled, '.') << "] " << p.done
       << "/" << p.total << "  ok " << p.success << " abort " << p.abort << " fail "
       << p.grasp_failure;
  if (p.physics_error) line << " pe " << p.physics_error;
  if (p.error) line << " err " << p.error;
  line << "  elapsed " << duration_text(p.elapsed_s) << " ETA " << duration_text(eta);
  if (tty) {
    std::cerr << "\r" << line.str() << "\x1b[K" << std::flush;
    if (p.done == p.total) std::cerr << "\n";
  } else {
    std::cerr << line.str() << "  " << p.last_key << " -> " << p.last_outcome << "\n" << std::flush;
  }
}

void run_experiment_command(const ExperimentCliOptions& o, const GlobalOptions& g) {
  backends::register_builtin_backends();
  const ObjectCatalog catalog = ObjectCatalog::load(g.data_dir + "/objects/catalog.json");
  const experiment::ExperimentSpec spec = experiment::load_experiment_spec(o.spec, g.data_dir);
  const experiment::Shard shard = experiment::parse_shard(o.shard);
  if (o.jobs < 1) throw InputError("--jobs " + std::to_string(o.jobs) + ": must be at least 1");

  if (o.list) {
    const experiment::ExpandedExperiment ex = experiment::expand_experiment(spec, catalog);
    for (const auto& t : ex.trials)
      if (shard.contains(t.index)) std::cout << t.index << "\t" << t.key << "\n";
    return;
  }

  const robot::PandaModel robot(robot::load_robot_description(g.data_dir + "/robots/panda.yaml"));
  experiment::ExperimentOptions options;
  options.out_dir = o.out;
  options.jobs = o.jobs;
  options.shard = shard;
  if (o.limit >= 0) options.limit = static_cast<std::size_t>(o.limit);
  options.fsync = o.fsync;
  if (!o.camera_calibration.empty())
    options.believed_T_flange_camera =
        calib::load_camera_calibration(o.camera_calibration).T_flange_camera;
  options.stop = &g_stop;
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  if (!g.json) {
    options.on_progress = [tty](const experiment::ExperimentProgress& p) {
      print_progress(p, tty);
    };
    options.on_message = [](const std::string& m) { std::cerr << m << "\n"; };
  }
  g_stop.store(false);
  set_stop_handlers(true);
  if (!g.json)
    std::cerr << "experiment " << spec.name << ": backend " << spec.backend << ", shard "
              << shard.index << "/" << shard.count << ", " << o.jobs << " job(s)\n";
  experiment::ExperimentSummary s;
  try {
    s = experiment::run_experiment(spec, catalog, robot, options);
  } catch (...) {
    set_stop_handlers(false);
    throw;
  }
  set_stop_handlers(false);

  if (g.json) {
    nlohmann::ordered_json j;
    j["experiment"] = spec.name;
    j["output"] = s.output;
    j["shard"] = o.shard;
    j["shard_trials"] = s.shard_trials;
    j["skipped"] = s.skipped;
    j["run"] = s.run;
    j["errors"] = s.errors;
    j["remaining"] = s.remaining;
    j["repaired"] = s.repaired;
    j["interrupted"] = s.interrupted;
    std::cout << j.dump() << "\n";
  } else {
    std::cerr << (s.interrupted && tty ? "\n" : "") << "experiment " << spec.name << ": " << s.run
              << " trial(s) run, " << s.skipped << " already done, " << s.remaining
              << " remaining of " << s.shard_trials << " in this shard -> " << s.output << "\n";
  }
  if (s.interrupted)
    throw Error("interrupted: " + std::to_string(s.remaining) +
                " trial(s) not run; rerun the same command to resume");
  if (s.errors > 0)
    throw Error(std::to_string(s.errors) +
                " trial(s) threw and were recorded with outcome \"error\" in " + s.output +
                " (see their message; delete those lines to retry them)");
}

}  // namespace

void register_experiment_command(CLI::App& app, const GlobalOptions& global) {
  auto opts = std::make_shared<ExperimentCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "experiment",
      "Run many trials (policies x scenes x seeds x sweeps) from an experiment spec, resumable");
  cmd->add_option("--config", opts->spec,
                  "Experiment spec YAML (e.g. benchmarks/paper_table2.yaml)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", opts->out,
                  "Output folder: <name>.jsonl (or <name>.shard-k-of-N.jsonl) and scenes/");
  cmd->add_option("--jobs", opts->jobs, "Trials run in parallel (worker processes)")
      ->capture_default_str();
  cmd->add_option("--shard", opts->shard, "Run shard k of N: every trial whose index % N == k-1")
      ->capture_default_str();
  cmd->add_option("--limit", opts->limit, "Run at most this many of the pending trials, then stop");
  cmd->add_flag("--fsync", opts->fsync,
                "fsync the output after every record (slower; survives power loss)");
  cmd->add_option(
         "--camera-calibration", opts->camera_calibration,
         "calib.yaml from `nbvgrasp calibrate`: the extrinsic every trial's planner believes "
         "(use a separate --out per calibration: it is not part of the trial keys)")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--list", opts->list,
                "Print the index and key of every trial of the shard and exit");
  cmd->callback([opts, &global] {
    if (!opts->list && opts->out.empty())
      throw InputError("experiment: --out is required (the results folder)");
    run_experiment_command(*opts, global);
  });
}

}  // namespace nbvgrasp::cli
