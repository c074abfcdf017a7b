#include "scene_provider.hpp"

#include <unistd.h>

#include <filesystem>
#include <system_error>

#include "experiment_internal.hpp"
#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::experiment::detail {

namespace fs = std::filesystem;
using sim::load_scene;

SceneProvider::SceneProvider(const ExperimentSpec& spec, const ExpandedExperiment& ex,
                             const ObjectCatalog& catalog, const std::string& out_dir)
    : spec_(spec), ex_(ex), catalog_(catalog), dir_(out_dir + "/scenes"), slots_(ex.scenes.size()) {
  // One generator for the run (per worker process): its search-tree cache is then built once,
  // not once per scene.
  if (spec.scenes.generated)
    generator_ = std::make_unique<sim::SceneGenerator>(catalog, spec.base, generator_options(spec));
}

const Scene& SceneProvider::get(std::size_t i) {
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

Scene SceneProvider::load_or_generate(const SceneRef& ref) {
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

}  // namespace nbvgrasp::experiment::detail
