#pragma once

// Helpers shared by the experiment's translation units (spec parser, expansion, runner); not
// installed.

#include <string>
#include <vector>

#include "nbvgrasp/experiment/experiment.hpp"
#include "nbvgrasp/physics/scene_generator.hpp"

namespace nbvgrasp::experiment::detail {

inline std::string join(const std::vector<std::string>& items, const std::string& sep) {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) out += (i ? sep : "") + items[i];
  return out;
}

// Scene generation of `scenes.generate`: the generator's defaults (4-8 objects, >= 70 % occlusion,
// ODE settling) with the spec's kind.
inline sim::SceneGeneratorOptions generator_options(const ExperimentSpec& spec) {
  sim::SceneGeneratorOptions o;
  o.kind = spec.scenes.kind;
  return o;
}

}  // namespace nbvgrasp::experiment::detail
