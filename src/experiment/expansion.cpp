// A spec into its trials: scenes, sweep combinations, trial keys (docs/EXPERIMENTS.md).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <unordered_set>
#include <utility>

#include <yaml-cpp/yaml.h>

#include "experiment_internal.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/experiment/experiment.hpp"
#include "nbvgrasp/grasp/grasp_detector.hpp"
#include "nbvgrasp/perception/detector.hpp"
#include "nbvgrasp/physics/physics_backend.hpp"
#include "nbvgrasp/physics/scene_generator.hpp"
#include "nbvgrasp/planning/policy.hpp"

namespace nbvgrasp::experiment {
namespace {

namespace fs = std::filesystem;
using detail::generator_options;
using detail::join;
using sim::backend_names;
using sim::load_scene;
using sim::SceneGenerator;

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

}  // namespace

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

}  // namespace nbvgrasp::experiment
