// The experiment spec (YAML) into an ExperimentSpec: every field checked, with the spec's file and
// field in each message (docs/EXPERIMENTS.md).
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>

#include <yaml-cpp/yaml.h>

#include "experiment_internal.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/experiment/experiment.hpp"

namespace nbvgrasp::experiment {
namespace {

namespace fs = std::filesystem;
using detail::join;

constexpr std::uint64_t kMaxSeedRange = 1000000;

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

}  // namespace nbvgrasp::experiment
