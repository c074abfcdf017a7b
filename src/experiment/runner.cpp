// run_experiment: resume from the output folder, hand the pending trials of this shard to the
// worker processes (or run them here), append one record per trial as it finishes.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <optional>
#include <set>
#include <string>
#include <utility>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/eval/ground_truth.hpp"
#include "nbvgrasp/experiment/experiment.hpp"
#include "nbvgrasp/loop/trial.hpp"
#include "nbvgrasp/physics/physics_backend.hpp"
#include "nbvgrasp/records/results_file.hpp"
#include "nbvgrasp/records/trial_record.hpp"
#include "output_files.hpp"
#include "scene_provider.hpp"
#include "worker_processes.hpp"

namespace nbvgrasp::experiment {
namespace {

namespace fs = std::filesystem;
using loop::run_trial;
using loop::TrialOptions;
using loop::TrialResult;
using records::read_results_file;
using records::ResultsFile;
using sim::PhysicsBackend;

// The record of a trial that threw instead of returning one.
std::string error_line(const ExperimentSpec& spec, const TrialSpec& t,
                       const std::string& scene_name, const std::string& message) {
  records::ErrorRecord e;
  e.scene = scene_name;
  e.seed = t.seed;
  e.backend = t.config.physics.backend;
  e.policy = t.policy;
  e.message = message;
  e.config_yaml = to_yaml(t.config);
  return records::dump_record(records::error_record(spec.name, t.key, t.sweep, e));
}

}  // namespace

ExperimentSummary run_experiment(const ExperimentSpec& spec, const ObjectCatalog& catalog,
                                 const robot::PandaModel& robot, const ExperimentOptions& options) {
  if (options.jobs < 1)
    throw InputError("--jobs " + std::to_string(options.jobs) + ": must be at least 1");
  if (options.out_dir.empty()) throw InputError("--out: an output folder is required");
  if (options.shard.count < 1 || options.shard.index < 1 ||
      options.shard.index > options.shard.count)
    throw InputError("--shard: expected 1 <= k <= N");
  auto note = [&](const std::string& m) {
    if (options.on_message) options.on_message(m);
  };

  // Everything that can fail, before any trial.
  const ExpandedExperiment ex = expand_experiment(spec, catalog);
  std::error_code ec;
  fs::create_directories(options.out_dir, ec);
  if (ec || !fs::is_directory(options.out_dir))
    throw InputError(options.out_dir + ": cannot create the output folder: " +
                     (ec ? ec.message() : std::string("not a directory")));
  ExperimentSummary summary;
  summary.output = experiment_output_path(options.out_dir, spec.name, options.shard);
  const std::string& path = summary.output;
  detail::AppendedResults out(path);

  // Resume: finished keys from every output file of this experiment; repair our own torn tail.
  std::set<std::string> spec_keys;
  for (const auto& t : ex.trials) spec_keys.insert(t.key);
  std::set<std::string> done;
  std::size_t foreign = 0;
  for (const std::string& file : detail::experiment_files(options.out_dir, spec.name)) {
    const bool own = fs::equivalent(file, path, ec);
    const ResultsFile rf = read_results_file(file);
    if (rf.torn_tail) {
      if (own) {
        out.truncate(rf.valid_bytes);
        summary.repaired = true;
        note("repaired " + path + ": removed a torn last line (" +
             std::to_string(rf.torn_text.size()) +
             " bytes, an interrupted write); its trial runs again");
      } else {
        note("note: " + file +
             " ends in an incomplete line (still being written, or interrupted); ignored here");
      }
    }
    for (const std::string& line : rf.lines) {
      const std::optional<std::string> key = records::experiment_record_key(line, spec.name);
      if (!key || !spec_keys.count(*key)) {
        ++foreign;
        continue;
      }
      if (!done.insert(*key).second)
        note("warning: " + file + ": key '" + *key + "' is recorded more than once");
    }
  }
  if (foreign > 0)
    note(
        "note: " + std::to_string(foreign) + " record(s) in " + options.out_dir +
        " do not belong to the trials of this spec (an earlier version of it?); kept, not counted");

  std::vector<const TrialSpec*> pending;
  for (const auto& t : ex.trials) {
    if (!options.shard.contains(t.index)) continue;
    ++summary.shard_trials;
    if (done.count(t.key))
      ++summary.skipped;
    else
      pending.push_back(&t);
  }
  if (options.limit && pending.size() > *options.limit) pending.resize(*options.limit);
  if (summary.skipped > 0)
    note("resuming: " + std::to_string(summary.skipped) + " of " +
         std::to_string(summary.shard_trials) + " trials of this shard are already in " +
         options.out_dir);

  detail::SceneProvider scenes(spec, ex, catalog, options.out_dir);
  eval::MeshQueryCache mesh_cache;
  // Trials are handed out in order; one writer appends the records and reports progress.
  std::size_t next = 0;
  std::string write_error;
  ExperimentProgress progress;
  progress.total = pending.size();
  progress.skipped = summary.skipped;
  const auto start = std::chrono::steady_clock::now();
  auto take = [&]() -> std::optional<std::size_t> {
    if (!write_error.empty() || next >= pending.size()) return std::nullopt;
    if (options.stop && options.stop->load()) return std::nullopt;
    return next++;
  };
  // One trial: its record line and outcome (never throws: a failure is an "error" record).
  auto run_one = [&](const TrialSpec& t) -> std::pair<std::string, std::string> {
    std::string scene_name = ex.scenes[t.scene].id;
    try {
      const Scene& scene = scenes.get(t.scene);
      scene_name = scene.name;
      TrialOptions topt;
      topt.seed = t.seed;
      topt.metrics = spec.metrics;
      topt.believed_T_flange_camera = options.believed_T_flange_camera;
      topt.mesh_cache = &mesh_cache;
      if (options.after_settle)
        topt.after_settle = [&options, &t](PhysicsBackend& b) { options.after_settle(t.key, b); };
      const TrialResult r = run_trial(scene, catalog, robot, t.config, topt);
      return {records::dump_record(records::experiment_record(spec.name, t.key, t.sweep,
                                                              records::trial_result_json(r))),
              to_string(r.outcome)};
    } catch (const std::exception& e) {
      return {error_line(spec, t, scene_name, e.what()), "error"};
    }
  };
  auto record = [&](const TrialSpec& t, const std::string& line, const std::string& outcome) {
    if (!write_error.empty()) return;
    try {
      out.append(line + "\n", options.fsync);
    } catch (const Error& e) {
      write_error = e.what();
      return;
    }
    ++summary.run;
    ++progress.done;
    if (outcome == "success")
      ++progress.success;
    else if (outcome == "abort")
      ++progress.abort;
    else if (outcome == "grasp-failure")
      ++progress.grasp_failure;
    else if (outcome == "physics-error")
      ++progress.physics_error;
    else
      ++progress.error;
    progress.last_key = t.key;
    progress.last_outcome = outcome;
    progress.elapsed_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (options.on_progress) options.on_progress(progress);
  };
  const int jobs = static_cast<int>(std::min<std::size_t>(
      static_cast<std::size_t>(options.jobs), std::max<std::size_t>(pending.size(), 1)));
  if (jobs <= 1) {
    while (const auto i = take()) {
      const auto [line, outcome] = run_one(*pending[*i]);
      record(*pending[*i], line, outcome);
    }
  } else {
    // Worker processes (worker_processes.hpp says why not threads). A worker returns
    // "<outcome>\n<record line>"; this process writes the records in the order they arrive.
    run_in_worker_processes(
        jobs,
        [&](std::size_t i) {
          const auto [line, outcome] = run_one(*pending[i]);
          return outcome + "\n" + line;
        },
        take,
        [&](std::size_t i, const std::string& result) {
          const std::size_t cut = result.find('\n');
          record(*pending[i], result.substr(cut + 1), result.substr(0, cut));
        },
        [&](std::size_t i, const std::string& why) {
          const TrialSpec& t = *pending[i];
          record(t, error_line(spec, t, ex.scenes[t.scene].id, why), "error");
        });
  }
  if (!write_error.empty()) throw InputError(write_error);
  summary.errors = progress.error;
  summary.remaining = summary.shard_trials - summary.skipped - summary.run;
  summary.interrupted = options.stop && options.stop->load() && summary.run < pending.size();
  return summary;
}

}  // namespace nbvgrasp::experiment
