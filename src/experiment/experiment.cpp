#include "nbvgrasp/experiment/experiment.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <unordered_set>
#include <utility>

#include <yaml-cpp/yaml.h>
#include <nlohmann/json.hpp>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/eval/ground_truth.hpp"
#include "nbvgrasp/grasp/grasp_detector.hpp"
#include "nbvgrasp/loop/trial.hpp"
#include "nbvgrasp/perception/detector.hpp"
#include "nbvgrasp/planning/policy.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/physics/physics_backend.hpp"
#include "nbvgrasp/physics/scene_generator.hpp"
#include "worker_processes.hpp"

namespace nbvgrasp::experiment {
namespace {

namespace fs = std::filesystem;
using loop::run_trial;
using loop::TrialOptions;
using loop::TrialResult;
using sim::backend_names;
using sim::load_scene;
using sim::PhysicsBackend;
using records::read_results_file;
using records::ResultsFile;
using sim::SceneGenerator;
using sim::SceneGeneratorOptions;

constexpr std::uint64_t kMaxSeedRange = 1000000;

std::string join(const std::vector<std::string>& items, const std::string& sep) {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) out += (i ? sep : "") + items[i];
  return out;
}

// ---- spec parsing ----

class SpecParser {
 public:
  SpecParser(std::string source, std::string base_dir, std::string data_dir)
      : source_(std::move(source)),
        base_dir_(std::move(base_dir)),
        data_dir_(std::move(data_dir)) {}

  ExperimentSpec parse(const std::string& text) {
    YAML::Node loaded;
    try {
      loaded = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      fail("", "invalid YAML at line " + std::to_string(e.mark.line + 1) + ": " + e.msg);
    }
    const YAML::Node& root = loaded;  // const: lookups of absent keys must not insert them
    if (!root.IsMap())
      fail("", "expected a mapping at the top level (experiment, policies, scenes, ...)");
    check_keys(root, "",
               {"experiment", "description", "base_config", "backend", "overrides", "policies",
                "scenes", "trial_seeds", "sweeps", "sweep_mode", "metrics"});
    ExperimentSpec spec;
    spec.source = source_;
    spec.name = require_string(root, "experiment");
    if (spec.name.empty() ||
        spec.name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                    "0123456789-_.") != std::string::npos ||
        spec.name[0] == '.')
      fail("experiment",
           "'" + spec.name +
               "' must be letters, digits, '-', '_' or '.' (it names the output file)");
    if (root["description"]) spec.description = scalar(root["description"], "description");

    // Base config, then the overrides in the order listed.
    std::string base_path = data_dir_ + "/configs/paper.yaml";
    if (root["base_config"]) base_path = resolve(scalar(root["base_config"], "base_config"));
    try {
      spec.base = load_config(base_path);
    } catch (const ConfigError& e) {
      fail("base_config", e.what());
    }
    if (root["overrides"]) {
      const YAML::Node& o = root["overrides"];
      if (!o.IsMap()) fail("overrides", "expected a mapping of section.key: value");
      for (const auto& kv : o) {
        const std::string key = kv.first.as<std::string>();
        check_assignable(key, "overrides." + key);
        const std::string value = value_text(kv.second, "overrides." + key);
        try {
          apply_override(&spec.base, key + "=" + value);
          spec.base.validate();
        } catch (const ConfigError& e) {
          fail("overrides." + key, e.what());
        }
        spec.overrides.emplace_back(key, value);
      }
    }
    spec.backend = root["backend"] ? scalar(root["backend"], "backend") : spec.base.physics.backend;
    if (spec.backend.empty()) fail("backend", "must not be empty");

    const YAML::Node& policies = require(root, "policies");
    if (!policies.IsSequence() || policies.size() == 0)
      fail("policies", "expected a non-empty list of policy names");
    for (std::size_t i = 0; i < policies.size(); ++i) {
      const std::string p = scalar(policies[i], "policies[" + std::to_string(i) + "]");
      if (std::find(spec.policies.begin(), spec.policies.end(), p) != spec.policies.end())
        fail("policies[" + std::to_string(i) + "]", "'" + p + "' is listed twice");
      spec.policies.push_back(p);
    }

    parse_scenes(require(root, "scenes"), &spec.scenes);

    if (root["trial_seeds"]) {
      const YAML::Node& s = root["trial_seeds"];
      if (!(s.IsScalar() && s.as<std::string>() == "scene"))
        spec.trial_seeds = seed_list(s, "trial_seeds", /*allow_scene=*/true);
    }

    if (root["metrics"]) {
      const std::string m = scalar(root["metrics"], "metrics");
      if (m == "true")
        spec.metrics = true;
      else if (m == "false")
        spec.metrics = false;
      else
        fail("metrics", "'" + m + "' is not true or false");
    }

    if (root["sweep_mode"]) {
      const std::string m = scalar(root["sweep_mode"], "sweep_mode");
      if (m == "product")
        spec.sweep_mode = SweepMode::kProduct;
      else if (m == "separate")
        spec.sweep_mode = SweepMode::kSeparate;
      else
        fail("sweep_mode", "'" + m + "' is not one of product, separate");
    }
    if (root["sweeps"]) {
      const YAML::Node& s = root["sweeps"];
      if (!s.IsMap()) fail("sweeps", "expected a mapping of section.key: [values]");
      for (const auto& kv : s) {
        Sweep sweep;
        sweep.key = kv.first.as<std::string>();
        const std::string field = "sweeps." + sweep.key;
        check_assignable(sweep.key, field);
        if (!kv.second.IsSequence() || kv.second.size() == 0)
          fail(field, "expected a non-empty list of values");
        for (std::size_t i = 0; i < kv.second.size(); ++i) {
          const std::string f = field + "[" + std::to_string(i) + "]";
          const std::string value = value_text(kv.second[i], f);
          Config probe = spec.base;
          try {
            apply_override(&probe, sweep.key + "=" + value);
            probe.validate();
          } catch (const ConfigError& e) {
            fail(f, e.what());
          }
          if (std::find(sweep.values.begin(), sweep.values.end(), value) != sweep.values.end())
            fail(f, "value " + value + " is listed twice");
          sweep.values.push_back(value);
        }
        spec.sweeps.push_back(std::move(sweep));
      }
    }
    return spec;
  }

 private:
  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw ConfigError(source_ + ": " + (field.empty() ? "" : field + ": ") + what);
  }

  std::string resolve(const std::string& path) const {
    if (path.empty() || fs::path(path).is_absolute()) return path;
    return (fs::path(base_dir_) / path).lexically_normal().string();
  }

  void check_keys(const YAML::Node& node, const std::string& where,
                  const std::vector<std::string>& known) const {
    for (const auto& kv : node) {
      const std::string key = kv.first.as<std::string>();
      if (std::find(known.begin(), known.end(), key) == known.end())
        fail(where.empty() ? key : where + "." + key, "unknown key '" + key + "'" +
                                                          (where.empty() ? "" : " in " + where) +
                                                          "; known keys: " + join(known, ", "));
    }
  }

  const YAML::Node require(const YAML::Node& node, const std::string& key) const {
    if (!node[key]) fail(key, "missing (required)");
    return node[key];
  }

  std::string scalar(const YAML::Node& node, const std::string& field) const {
    if (!node.IsScalar()) fail(field, "expected a single value");
    return node.as<std::string>();
  }

  std::string require_string(const YAML::Node& node, const std::string& key) const {
    return scalar(require(node, key), key);
  }

  // A config value as override text: scalars as written, sequences (workspace.origin) in flow
  // style.
  std::string value_text(const YAML::Node& node, const std::string& field) const {
    if (node.IsScalar()) return node.as<std::string>();
    if (node.IsSequence()) {
      std::vector<std::string> items;
      for (std::size_t i = 0; i < node.size(); ++i)
        items.push_back(scalar(node[i], field + "[" + std::to_string(i) + "]"));
      return "[" + join(items, ", ") + "]";
    }
    fail(field, "expected a value or a list of numbers");
  }

  void check_assignable(const std::string& key, const std::string& field) const {
    if (key == "planner.policy") fail(field, "set the policies with the top-level 'policies' list");
    if (key == "physics.backend") fail(field, "set the engine with the top-level 'backend' key");
    const auto keys = config_keys();
    if (std::find(keys.begin(), keys.end(), key) == keys.end())
      fail(field,
           "unknown config key '" + key + "' (expected section.key as in data/configs/paper.yaml)");
  }

  std::uint64_t seed_value(const YAML::Node& node, const std::string& field) const {
    const std::string text = scalar(node, field);
    if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos)
      fail(field, "'" + text + "' is not a non-negative integer seed");
    errno = 0;
    const unsigned long long v = std::strtoull(text.c_str(), nullptr, 10);
    if (errno == ERANGE) fail(field, "'" + text + "' is out of range");
    return static_cast<std::uint64_t>(v);
  }

  // A list of seeds, or {from: a, to: b} (inclusive).
  std::vector<std::uint64_t> seed_list(const YAML::Node& node, const std::string& field,
                                       bool allow_scene) const {
    std::vector<std::uint64_t> out;
    if (node.IsSequence()) {
      if (node.size() == 0) fail(field, "expected a non-empty list of seeds");
      std::set<std::uint64_t> seen;
      for (std::size_t i = 0; i < node.size(); ++i) {
        const std::string f = field + "[" + std::to_string(i) + "]";
        const std::uint64_t s = seed_value(node[i], f);
        if (!seen.insert(s).second) fail(f, "seed " + std::to_string(s) + " is listed twice");
        out.push_back(s);
      }
      return out;
    }
    if (node.IsMap()) {
      check_keys(node, field, {"from", "to"});
      const std::uint64_t from = seed_value(require_in(node, "from", field), field + ".from");
      const std::uint64_t to = seed_value(require_in(node, "to", field), field + ".to");
      if (to < from)
        fail(field, "to (" + std::to_string(to) + ") is below from (" + std::to_string(from) + ")");
      if (to - from >= kMaxSeedRange)
        fail(field, "more than " + std::to_string(kMaxSeedRange) + " seeds");
      for (std::uint64_t s = from; s <= to; ++s) out.push_back(s);
      return out;
    }
    fail(field, std::string("expected a list of seeds or {from: a, to: b}") +
                    (allow_scene ? " or 'scene'" : ""));
  }

  const YAML::Node require_in(const YAML::Node& node, const std::string& key,
                              const std::string& field) const {
    if (!node[key]) fail(field + "." + key, "missing (required)");
    return node[key];
  }

  void parse_scenes(const YAML::Node& node, SceneSource* out) const {
    if (!node.IsMap()) fail("scenes", "expected a mapping with 'files' or 'generate'");
    check_keys(node, "scenes", {"files", "generate"});
    if (node["files"] && node["generate"])
      fail("scenes", "give either 'files' or 'generate', not both");
    if (node["files"]) {
      const YAML::Node& f = node["files"];
      if (!f.IsSequence() || f.size() == 0)
        fail("scenes.files", "expected a non-empty list of scene files");
      for (std::size_t i = 0; i < f.size(); ++i)
        out->files.push_back(resolve(scalar(f[i], "scenes.files[" + std::to_string(i) + "]")));
      return;
    }
    if (!node["generate"])
      fail("scenes", "give 'files' (a list of scene JSON files) or 'generate'");
    const YAML::Node& g = node["generate"];
    if (!g.IsMap()) fail("scenes.generate", "expected a mapping with kind and seeds");
    check_keys(g, "scenes.generate", {"kind", "seeds"});
    out->generated = true;
    if (g["kind"]) out->kind = scalar(g["kind"], "scenes.generate.kind");
    if (out->kind != "packed" && out->kind != "pile")
      fail("scenes.generate.kind", "'" + out->kind + "' is not one of packed, pile");
    out->seeds =
        seed_list(require_in(g, "seeds", "scenes.generate"), "scenes.generate.seeds", false);
  }

  std::string source_;
  std::string base_dir_;
  std::string data_dir_;
};

// ---- expansion ----

// Shortest decimal text that reads back as the same double.
std::string shortest_double(double x) {
  char buf[64];
  for (int p = 1; p <= 17; ++p) {
    std::snprintf(buf, sizeof buf, "%.*g", p, x);
    if (std::strtod(buf, nullptr) == x) break;
  }
  return buf;
}

std::string canonical_scalar(const std::string& s) {
  if (s.find_first_of(".eE") != std::string::npos) {
    char* end = nullptr;
    const double x = std::strtod(s.c_str(), &end);
    if (end && *end == '\0' && std::isfinite(x)) return shortest_double(x);
  }
  return s;
}

// The value of `key` in `config` as the trial key shows it (independent of how the spec wrote it).
std::string canonical_value(const Config& config, const std::string& key) {
  const auto dot = key.find('.');
  const YAML::Node node = YAML::Load(to_yaml(config))[key.substr(0, dot)][key.substr(dot + 1)];
  if (node.IsSequence()) {
    std::vector<std::string> items;
    for (const auto& item : node) items.push_back(canonical_scalar(item.as<std::string>()));
    return "[" + join(items, ",") + "]";
  }
  return canonical_scalar(node.as<std::string>());
}

void check_key_part(const std::string& text, const std::string& what, const std::string& source) {
  if (text.empty() || text.find_first_of("|=\n") != std::string::npos)
    throw InputError(source + ": " + what + " '" + text +
                     "' is empty or contains '|', '=' or a newline "
                     "(it is part of the trial key)");
}

void check_registered(const std::string& name, const std::vector<std::string>& known,
                      const std::string& what, const std::string& field, const std::string& source,
                      const std::string& hint) {
  if (std::find(known.begin(), known.end(), name) != known.end()) return;
  throw ConfigError(source + ": " + field + ": unknown " + what + " '" + name + "' (registered: " +
                    (known.empty() ? "none; " + hint : join(known, ", ")) + ")");
}

// ---- output ----

std::string errno_text() { return std::strerror(errno); }

void write_all(int fd, const std::string& data, const std::string& path) {
  std::size_t written = 0;
  while (written < data.size()) {
    const ssize_t n = ::write(fd, data.data() + written, data.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw InputError(path + ": write failed: " + errno_text());
    }
    written += static_cast<std::size_t>(n);
  }
}

// The record of a trial that threw instead of returning one.
std::string error_line(const ExperimentSpec& spec, const TrialSpec& t, const std::string& scene_name,
                       const std::string& message) {
  records::ErrorRecord e;
  e.scene = scene_name;
  e.seed = t.seed;
  e.backend = t.config.physics.backend;
  e.policy = t.policy;
  e.message = message;
  e.config_yaml = to_yaml(t.config);
  return records::dump_record(records::error_record(spec.name, t.key, t.sweep, e));
}

// Output files of this experiment in `dir` whose finished keys count: <name>.jsonl and every shard
// file.
std::vector<std::string> experiment_files(const std::string& dir, const std::string& name) {
  std::vector<std::string> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return out;
  const std::string plain = name + ".jsonl";
  const std::string shard_prefix = name + ".shard-";
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string f = entry.path().filename().string();
    const bool is_shard = f.size() > shard_prefix.size() + 6 &&
                          f.compare(0, shard_prefix.size(), shard_prefix) == 0 &&
                          f.compare(f.size() - 6, 6, ".jsonl") == 0;
    if (f == plain || is_shard) out.push_back(entry.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

// Scene generation of `scenes.generate`: the generator's defaults (4-8 objects, >= 70 % occlusion,
// ODE settling) with the spec's kind.
SceneGeneratorOptions generator_options(const ExperimentSpec& spec) {
  SceneGeneratorOptions o;
  o.kind = spec.scenes.kind;
  return o;
}

}  // namespace

ExperimentSpec parse_experiment_spec(const std::string& yaml_text, const std::string& source,
                                     const std::string& base_dir, const std::string& data_dir) {
  return SpecParser(source, base_dir, data_dir).parse(yaml_text);
}

ExperimentSpec load_experiment_spec(const std::string& path, const std::string& data_dir) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open the experiment spec");
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string dir = fs::path(path).parent_path().string();
  return parse_experiment_spec(buffer.str(), path, dir.empty() ? "." : dir, data_dir);
}

ExpandedExperiment expand_experiment(const ExperimentSpec& spec, const ObjectCatalog& catalog) {
  planning::register_builtin_policies();
  perception::register_builtin_detectors();
  grasp::register_builtin_grasp_detectors();
  const std::string& src = spec.source;
  ExpandedExperiment ex;

  // Scenes.
  std::set<std::string> ids;
  if (spec.scenes.generated) {
    SceneGenerator check(catalog, spec.base,
                         generator_options(spec));  // bad options fail here, not per trial
    for (const std::uint64_t seed : spec.scenes.seeds) {
      SceneRef ref;
      ref.id = spec.scenes.kind + "-" + std::to_string(seed);
      ref.seed = seed;
      if (!ids.insert(ref.id).second) continue;
      ex.scenes.push_back(ref);
      ex.loaded_scenes.emplace_back();
    }
  }
  for (std::size_t i = 0; i < spec.scenes.files.size(); ++i) {
    const std::string& file = spec.scenes.files[i];
    Scene scene;
    try {
      scene = load_scene(file, catalog);
    } catch (const Error& e) {
      throw InputError(src + ": scenes.files[" + std::to_string(i) + "]: " + e.what());
    }
    SceneRef ref;
    ref.id = scene.name.empty() ? fs::path(file).stem().string() : scene.name;
    ref.file = file;
    ref.seed = scene.seed;
    check_key_part(ref.id, "scene name of " + file, src);
    if (!ids.insert(ref.id).second)
      throw InputError(src + ": scenes.files[" + std::to_string(i) + "]: scene name '" + ref.id +
                       "' is used by an earlier file; scene names must be unique (they are part of "
                       "the trial key)");
    ex.scenes.push_back(ref);
    ex.loaded_scenes.push_back(std::move(scene));
  }

  // Sweep combinations: each is the list of (key, spec value) to apply.
  std::vector<std::vector<std::pair<std::string, std::string>>> combos;
  if (spec.sweeps.empty()) {
    combos.emplace_back();
  } else if (spec.sweep_mode == SweepMode::kSeparate) {
    for (const Sweep& s : spec.sweeps)
      for (const std::string& v : s.values) combos.push_back({{s.key, v}});
  } else {
    combos.emplace_back();
    for (const Sweep& s : spec.sweeps) {
      std::vector<std::vector<std::pair<std::string, std::string>>> next;
      for (const auto& c : combos)
        for (const std::string& v : s.values) {
          auto n = c;
          n.emplace_back(s.key, v);
          next.push_back(std::move(n));
        }
      combos = std::move(next);
    }
  }

  const std::vector<std::string> backends = backend_names();
  const std::vector<std::string> policies = planning::policy_names();
  const std::vector<std::string> detectors = perception::detector_names();
  const std::vector<std::string> grasp_detectors = grasp::grasp_detector_names();
  check_registered(spec.backend, backends, "backend", "backend", src,
                   "call backends::register_builtin_backends() first");

  std::unordered_set<std::string> keys;
  std::size_t index = 0;
  for (std::size_t pi = 0; pi < spec.policies.size(); ++pi) {
    const std::string& policy = spec.policies[pi];
    const std::string pfield = "policies[" + std::to_string(pi) + "]";
    check_key_part(policy, "policy", src);
    check_registered(policy, policies, "policy", pfield, src,
                     "call planning::register_builtin_policies() first");
    for (const auto& combo : combos) {
      Config config = spec.base;
      config.physics.backend = spec.backend;
      config.planner.policy = policy;
      std::string field = pfield;
      try {
        for (const auto& [k, v] : combo) {
          field = "sweeps." + k;
          apply_override(&config, k + "=" + v);
        }
        field = pfield;
        config.validate();
        planning::make_policy(policy, config);
      } catch (const Error& e) {
        throw ConfigError(src + ": " + field + ": " + e.what());
      }
      check_registered(config.detector.name, detectors, "detector", "detector.name", src,
                       "call perception::register_builtin_detectors() first");
      check_registered(config.grasp.detector, grasp_detectors, "grasp detector", "grasp.detector",
                       src, "call grasp::register_builtin_grasp_detectors() first");
      std::vector<std::pair<std::string, std::string>> sweep;
      std::string prefix = "policy=" + policy;
      for (const Sweep& s : spec.sweeps) {
        const std::string value = canonical_value(config, s.key);
        sweep.emplace_back(s.key, value);
        prefix += "|" + s.key + "=" + value;
      }
      for (std::size_t si = 0; si < ex.scenes.size(); ++si) {
        const std::vector<std::uint64_t> seeds =
            spec.trial_seeds.empty() ? std::vector<std::uint64_t>{ex.scenes[si].seed}
                                     : spec.trial_seeds;
        for (const std::uint64_t seed : seeds) {
          TrialSpec t;
          t.key = prefix + "|scene=" + ex.scenes[si].id + "|seed=" + std::to_string(seed);
          if (!keys.insert(t.key).second)
            continue;  // identical trial from another sweep combination
          t.index = index++;
          t.policy = policy;
          t.sweep = sweep;
          t.scene = si;
          t.seed = seed;
          t.config = config;
          ex.trials.push_back(std::move(t));
        }
      }
    }
  }
  return ex;
}

Shard parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  auto bad = [&]() -> Shard {
    throw InputError("--shard '" + text + "': expected k/N with 1 <= k <= N (e.g. 3/10)");
  };
  if (slash == std::string::npos) return bad();
  const std::string k = text.substr(0, slash), n = text.substr(slash + 1);
  if (k.empty() || n.empty() || k.find_first_not_of("0123456789") != std::string::npos ||
      n.find_first_not_of("0123456789") != std::string::npos || k.size() > 9 || n.size() > 9)
    return bad();
  Shard s;
  s.index = std::stoi(k);
  s.count = std::stoi(n);
  if (s.count < 1 || s.index < 1 || s.index > s.count) return bad();
  return s;
}

std::string experiment_output_path(const std::string& out_dir, const std::string& name,
                                   const Shard& shard) {
  const std::string file = shard.count == 1 ? name + ".jsonl"
                                            : name + ".shard-" + std::to_string(shard.index) +
                                                  "-of-" + std::to_string(shard.count) + ".jsonl";
  return (fs::path(out_dir) / file).string();
}

namespace {

// Generated scenes of one run: each made when a trial first needs it, kept on disk and read back
// from there, so every policy, sweep value, worker and later run of the experiment sees the same
// bytes. Worker processes each have their own provider; two that need a new scene at once both
// generate it (the same bytes, from its seed) and the atomic rename keeps one file.
class SceneProvider {
 public:
  SceneProvider(const ExperimentSpec& spec, const ExpandedExperiment& ex,
                const ObjectCatalog& catalog, const std::string& out_dir)
      : spec_(spec),
        ex_(ex),
        catalog_(catalog),
        dir_(out_dir + "/scenes"),
        slots_(ex.scenes.size()) {
    // One generator for the run (per worker process): its search-tree cache is then built once,
    // not once per scene.
    if (spec.scenes.generated)
      generator_ = std::make_unique<SceneGenerator>(catalog, spec.base, generator_options(spec));
  }

  /// The scene of trial scene index i; throws the generator's error (recorded as that trial's
  /// error).
  const Scene& get(std::size_t i) {
    if (!spec_.scenes.generated) return ex_.loaded_scenes[i];
    Slot& slot = slots_[i];
    std::lock_guard<std::mutex> lock(slot.mutex);
    if (!slot.done) {
      slot.done = true;
      try {
        slot.scene = load_or_generate(ex_.scenes[i]);
      } catch (const std::exception& e) {
        slot.error = std::string("scene ") + ex_.scenes[i].id + ": " + e.what();
      }
    }
    if (!slot.error.empty()) throw InfeasibleError(slot.error);
    return slot.scene;
  }

 private:
  struct Slot {
    std::mutex mutex;
    bool done = false;
    Scene scene;
    std::string error;
  };

  Scene load_or_generate(const SceneRef& ref) {
    const std::string path = dir_ + "/" + ref.id + ".json";
    if (fs::exists(path)) return load_scene(path, catalog_);
    Scene scene = generator_->generate(ref.seed).scene;
    std::error_code ec;
    fs::create_directories(dir_, ec);
    const std::string tmp =
        path + ".tmp" + std::to_string(::getpid()) + "-" + std::to_string(ref.seed);
    save_scene(tmp, scene);
    fs::rename(tmp, path, ec);  // atomic: a killed run never leaves half a scene behind
    if (ec) throw InputError(path + ": cannot store the generated scene: " + ec.message());
    // The trials use the stored scene, not the generator's: its quaternions do not give back the
    // generator's rotation matrices bit for bit, and a later run (resumed, another shard) can only
    // load the file. Physics turns such last-bit differences into different outcomes.
    return load_scene(path, catalog_);
  }

  const ExperimentSpec& spec_;
  const ExpandedExperiment& ex_;
  const ObjectCatalog& catalog_;
  std::string dir_;
  std::vector<Slot> slots_;
  std::unique_ptr<SceneGenerator> generator_;  ///< generated scenes only
};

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
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) throw InputError(path + ": cannot open for appending: " + errno_text());
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0)
    throw InputError(path + ": locked by another running `nbvgrasp experiment` (" + errno_text() +
                     "); wait for it or give this run another --out");

  // Resume: finished keys from every output file of this experiment; repair our own torn tail.
  std::set<std::string> spec_keys;
  for (const auto& t : ex.trials) spec_keys.insert(t.key);
  std::set<std::string> done;
  std::size_t foreign = 0;
  for (const std::string& file : experiment_files(options.out_dir, spec.name)) {
    const bool own = fs::equivalent(file, path, ec);
    const ResultsFile rf = read_results_file(file);
    if (rf.torn_tail) {
      if (own) {
        if (::ftruncate(fd, static_cast<off_t>(rf.valid_bytes)) != 0)
          throw InputError(path + ": cannot truncate the torn last line: " + errno_text());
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
      const auto j = nlohmann::json::parse(line);
      const auto it = j.find("key");
      if (it == j.end() || !it->is_string() || !spec_keys.count(it->get<std::string>()) ||
          !j.contains("experiment") || !j["experiment"].is_string() ||
          j["experiment"].get<std::string>() != spec.name) {
        ++foreign;
        continue;
      }
      if (!done.insert(it->get<std::string>()).second)
        note("warning: " + file + ": key '" + it->get<std::string>() +
             "' is recorded more than once");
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

  SceneProvider scenes(spec, ex, catalog, options.out_dir);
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
      return {records::dump_record(
                  records::experiment_record(spec.name, t.key, t.sweep, records::trial_result_json(r))),
              to_string(r.outcome)};
    } catch (const std::exception& e) {
      return {error_line(spec, t, scene_name, e.what()), "error"};
    }
  };
  auto record = [&](const TrialSpec& t, const std::string& line, const std::string& outcome) {
    if (!write_error.empty()) return;
    try {
      write_all(fd, line + "\n", path);
      if (options.fsync && ::fsync(fd) != 0)
        throw InputError(path + ": fsync failed: " + errno_text());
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
