#pragma once

#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "nbvgrasp/core/config.hpp"

namespace nbvgrasp::cli {

/// --config FILE and repeated --set section.key=value, shared by every command that runs trials.
struct ConfigOptions {
  std::string file;
  std::vector<std::string> overrides;

  void add(CLI::App* cmd) {
    cmd->add_option("--config", file, "YAML configuration (default: <data>/configs/paper.yaml)");
    cmd->add_option("--set", overrides, "Override one key: section.key=value (repeatable)");
  }
  Config load(const GlobalOptions& g) const {
    Config c = load_config(file.empty() ? g.data_dir + "/configs/paper.yaml" : file);
    for (const auto& s : overrides) apply_override(&c, s);
    return c;
  }
};

}  // namespace nbvgrasp::cli
