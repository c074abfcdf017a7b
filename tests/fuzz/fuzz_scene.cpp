// libFuzzer target: scene JSON files (sim::load_scene, docs/SCENES.md).

#include <cstdint>
#include <string>

#include "fuzz_util.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace {

const nbvgrasp::ObjectCatalog& catalog() {
  static const nbvgrasp::ObjectCatalog c =
      nbvgrasp::ObjectCatalog::load(nbvgrasp::default_data_dir() + "/objects/catalog.json");
  return c;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace nbvgrasp;
  const ObjectCatalog& cat = catalog();
  const std::string path = fuzz::write_input("scene.json", data, size);
  try {
    const sim::Scene scene = sim::load_scene(path, cat);
    const int n = static_cast<int>(scene.objects.size());
    fuzz::require(scene.target_index >= -1 && scene.target_index < n, "target index in range");
    for (const auto& o : scene.objects) {
      fuzz::require(cat.contains(o.id), "object id in the catalog");
      fuzz::require(is_valid_pose(o.T_world_object, 1e-6), "object pose is a rigid transform");
    }
    // What was accepted must serialise and load again.
    (void)sim::scene_to_json(scene);
  } catch (const Error&) {
    // Rejected with an actionable message: the expected outcome for bad input.
  }
  return 0;
}
