#pragma once

#include <cstddef>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/experiment/experiment.hpp"
#include "nbvgrasp/physics/scene_generator.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::experiment::detail {

// Generated scenes of one run: each made when a trial first needs it, kept on disk and read back
// from there, so every policy, sweep value, worker and later run of the experiment sees the same
// bytes. Worker processes each have their own provider; two that need a new scene at once both
// generate it (the same bytes, from its seed) and the atomic rename keeps one file.
class SceneProvider {
 public:
  SceneProvider(const ExperimentSpec& spec, const ExpandedExperiment& ex,
                const ObjectCatalog& catalog, const std::string& out_dir);

  /// The scene of trial scene index i; throws the generator's error (recorded as that trial's
  /// error).
  const Scene& get(std::size_t i);

 private:
  struct Slot {
    std::mutex mutex;
    bool done = false;
    Scene scene;
    std::string error;
  };

  Scene load_or_generate(const SceneRef& ref);

  const ExperimentSpec& spec_;
  const ExpandedExperiment& ex_;
  const ObjectCatalog& catalog_;
  std::string dir_;
  std::vector<Slot> slots_;
  std::unique_ptr<sim::SceneGenerator> generator_;  ///< generated scenes only
};

}  // namespace nbvgrasp::experiment::detail
