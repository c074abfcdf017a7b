#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/records/results_file.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp {
class ObjectCatalog;
namespace robot {
class PandaModel;
}
}  // namespace nbvgrasp

namespace nbvgrasp::sim {
class PhysicsBackend;
}  // namespace nbvgrasp::sim

namespace nbvgrasp::experiment {

using sim::Scene;

/// How the values of several sweeps combine (docs/EXPERIMENTS.md).
enum class SweepMode {
  kProduct,   ///< every combination of the sweep values (cartesian product)
  kSeparate,  ///< one sweep varied at a time, the others at their base value (paper Table 3)
};

/// One parameter sweep: a config key and the values it takes (as written in the spec).
struct Sweep {
  std::string key;                  ///< "section.name", e.g. "planner.alpha"
  std::vector<std::string> values;  ///< YAML scalars, applied with apply_override
};

/// Where the scenes of an experiment come from: a list of scene files, or seeded generation.
struct SceneSource {
  std::vector<std::string> files;    ///< scene JSON paths (resolved against the spec's folder)
  bool generated = false;            ///< true: scenes.generate
  std::string kind = "packed";       ///< generated: packed | pile
  std::vector<std::uint64_t> seeds;  ///< generated: one scene per seed
};

/// An experiment specification: the YAML file of benchmarks/*.yaml (docs/EXPERIMENTS.md).
struct ExperimentSpec {
  std::string name;  ///< output file <out>/<name>.jsonl; letters, digits, '-', '_', '.'
  std::string description;
  std::string source;  ///< the spec file (for messages)
  Config base;         ///< base_config with the overrides applied (policy and backend not yet)
  std::vector<std::pair<std::string, std::string>> overrides;  ///< as listed, for the record
  std::string backend;                                         ///< physics.backend of every trial
  std::vector<std::string> policies;
  SceneSource scenes;
  /// Trial seeds; empty = each trial uses its scene's seed (`trial_seeds: scene`).
  std::vector<std::uint64_t> trial_seeds;
  std::vector<Sweep> sweeps;
  SweepMode sweep_mode = SweepMode::kProduct;
  /// `metrics: true`: every trial evaluates its map after each view against mesh ground truth
  /// (TrialOptions::metrics), which `report` turns into coverage curves.
  bool metrics = false;
};

/// Parses a spec file. Relative paths in it (base_config, scene files) are resolved against the
/// spec file's folder; an absent base_config means <data_dir>/configs/paper.yaml. Unknown keys,
/// wrong types, empty lists, bad ranges, unknown config keys and out-of-range override/sweep values
/// throw ConfigError "<file>: <field>: <problem>".
ExperimentSpec load_experiment_spec(const std::string& path, const std::string& data_dir);

/// Same on YAML text; `source` names it in messages and `base_dir` resolves relative paths.
ExperimentSpec parse_experiment_spec(const std::string& yaml_text, const std::string& source,
                                     const std::string& base_dir, const std::string& data_dir);

/// A scene the trials of an experiment use, identified by a stable id.
struct SceneRef {
  std::string id;          ///< key part: the scene file's name, or "<kind>-<seed>" when generated
  std::string file;        ///< scene file (empty for generated scenes)
  std::uint64_t seed = 0;  ///< scene seed (file: the scene's own seed field)
};

/// One trial of the expansion.
struct TrialSpec {
  std::size_t index = 0;  ///< position in the full expansion (the sharding index)
  std::string key;  ///< stable id, e.g. "policy=semantic|planner.alpha=0.5|scene=pile-17|seed=17"
  std::string policy;
  /// The swept keys and their canonical values (as they appear in the key), in spec order.
  std::vector<std::pair<std::string, std::string>> sweep;
  std::size_t scene = 0;  ///< index into ExpandedExperiment::scenes
  std::uint64_t seed = 0;
  Config config;  ///< every parameter of this trial, validated
};

struct ExpandedExperiment {
  std::vector<SceneRef> scenes;
  /// File scenes, loaded and validated. Generated scenes are empty placeholders here:
  /// run_experiment generates each once on first use (SceneGenerator, ODE settling, seeded) and
  /// keeps it as <out>/scenes/<id>.json, which later runs and the other policies' trials load
  /// instead.
  std::vector<Scene> loaded_scenes;
  std::vector<TrialSpec> trials;  ///< deterministic order: policy, sweep combination, scene, seed
};

/// Expands a spec into trials: for each policy (listed order), each sweep combination (spec order,
/// the first sweep varying slowest), each scene, each trial seed. Identical trials (same key) are
/// kept once. Validates everything that can fail before a trial starts: every trial's config, the
/// policy, backend, detector and grasp detector names against the registries (register them first),
/// and every scene file against the catalog. Throws ConfigError / InputError naming the spec field.
ExpandedExperiment expand_experiment(const ExperimentSpec& spec, const ObjectCatalog& catalog);

/// `--shard k/N`: 1 <= k <= N. Trial i belongs to shard k when i % N == k - 1.
struct Shard {
  int index = 1;  ///< k, 1-based
  int count = 1;  ///< N
  bool contains(std::size_t trial_index) const {
    return static_cast<int>(trial_index % static_cast<std::size_t>(count)) == index - 1;
  }
};

/// Parses "k/N"; throws InputError naming the text when it is not 1 <= k <= N.
Shard parse_shard(const std::string& text);

/// The JSONL file a run of `shard` writes: <out>/<name>.jsonl, or
/// <out>/<name>.shard-<k>-of-<N>.jsonl.
std::string experiment_output_path(const std::string& out_dir, const std::string& name,
                                   const Shard& shard);

/// Progress of a running experiment, passed to the progress callback after every finished trial.
struct ExperimentProgress {
  std::size_t done = 0;     ///< trials finished in this run
  std::size_t total = 0;    ///< trials this run will execute
  std::size_t skipped = 0;  ///< trials of the shard already in the output
  double elapsed_s = 0.0;   ///< wall time since the first trial started
  std::string last_key;
  std::string last_outcome;
  std::size_t success = 0, abort = 0, grasp_failure = 0, physics_error = 0, error = 0;
};

struct ExperimentOptions {
  std::string out_dir;
  /// Worker processes (forked), each running whole trials; 1 = in this process. Records do not
  /// depend on it.
  int jobs = 1;
  Shard shard;
  std::optional<std::size_t> limit;  ///< run at most this many of the pending trials
  bool fsync = false;  ///< fsync the output after every line (survives power loss, slower)
  /// The camera extrinsic every trial's planner believes (TrialOptions::believed_T_flange_camera).
  std::optional<Pose> believed_T_flange_camera;
  /// Checked before each trial starts; when true no new trial starts (those in flight finish).
  const std::atomic<bool>* stop = nullptr;
  std::function<void(const ExperimentProgress&)> on_progress;  ///< called in this process
  std::function<void(const std::string&)> on_message;  ///< notes (resume, repair) for people
  /// Fault injection for tests (docs/RELIABILITY.md): called with each trial's key and engine after
  /// the settle (TrialOptions::after_settle), in the process running that trial. Null = nothing.
  std::function<void(const std::string& key, sim::PhysicsBackend&)> after_settle;
};

struct ExperimentSummary {
  std::string output;            ///< the JSONL file written
  std::size_t shard_trials = 0;  ///< trials in this shard
  std::size_t skipped = 0;       ///< already in the output files (finished earlier)
  std::size_t run = 0;           ///< finished in this run
  std::size_t errors = 0;        ///< of those, trials that threw (recorded with outcome "error")
  std::size_t remaining = 0;     ///< of the shard, neither skipped nor run (limit or interrupt)
  bool repaired = false;         ///< a torn last line was removed from the output
  bool interrupted = false;      ///< stopped by options.stop
};

/// Runs the trials of `options.shard` that are not yet in the output. Before any trial: creates
/// out_dir, opens and locks the shard's output for appending (InputError when that fails), reads
/// the finished keys of every <name>.jsonl / <name>.shard-*.jsonl in out_dir, and truncates a torn
/// last line of its own file (that trial reruns). Each finished trial is appended as one line
/// (trial_result_to_json with "experiment", "key" and "sweep" in front) and flushed. A trial that
/// throws is recorded with outcome "error" and its message. Backends must be registered
/// (backends::register_builtin_backends()) before this is called. With jobs > 1 the calling process
/// forks that many workers (each with a copy of the catalog and robot) and writes their records as
/// they arrive; a worker that dies leaves an "error" record for its trial. Call it from a process
/// whose other threads hold no locks the workers need (in the CLI it runs before any other thread).
ExperimentSummary run_experiment(const ExperimentSpec& spec, const ObjectCatalog& catalog,
                                 const robot::PandaModel& robot, const ExperimentOptions& options);

}  // namespace nbvgrasp::experiment
