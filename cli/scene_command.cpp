#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "config_options.hpp"
#include "nbvgrasp/backends/register_backends.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/physics/scene_generator.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::cli {
namespace {

struct SceneOptions {
  std::uint64_t seed = 0;
  std::string kind = "packed";
  std::string backend;  // empty: physics.backend of the configuration
  std::string out;
  int min_objects = 4;
  int max_objects = 8;
  int max_attempts = 100;
  ConfigOptions config;
};

void run_generate(const SceneOptions& o, const GlobalOptions& g) {
  backends::register_builtin_backends();
  const Config config = o.config.load(g);
  const ObjectCatalog catalog = ObjectCatalog::load(g.data_dir + "/objects/catalog.json");
  sim::SceneGeneratorOptions so;
  so.kind = o.kind;
  so.backend = o.backend.empty() ? config.physics.backend : o.backend;
  so.min_objects = o.min_objects;
  so.max_objects = o.max_objects;
  so.max_attempts = o.max_attempts;
  const sim::SceneGenerator generator(catalog, config, so);
  if (!g.json)
    std::cerr << "generating a " << o.kind << " scene (seed " << o.seed << ", " << so.backend
              << ")...\n";
  const sim::GeneratedScene gen = generator.generate(o.seed);
  sim::save_scene(o.out, gen.scene);
  const sim::Scene& s = gen.scene;
  if (g.json) {
    nlohmann::ordered_json j;
    j["out"] = o.out;
    j["name"] = s.name;
    j["seed"] = s.seed;
    j["objects"] = s.objects.size();
    j["target_index"] = s.target_index;
    j["target_id"] = s.objects[s.target_index].id;
    j["target_class"] = s.target_class;
    j["occlusion"] = s.occlusion;
    j["attempts"] = gen.attempts;
    j["rejections"] = gen.rejections;
    j["settle_time"] = gen.settle_time;
    std::cout << j.dump() << "\n";
  } else {
    for (const auto& r : gen.rejections) std::cerr << "  rejected " << r << "\n";
    std::cout << "wrote " << o.out << ": " << s.objects.size() << " objects, target "
              << s.objects[s.target_index].id << " (\"" << s.target_class << "\"), occlusion "
              << s.occlusion << ", " << gen.attempts << " attempt(s)\n";
  }
}

}  // namespace

void register_scene_command(CLI::App& app, const GlobalOptions& global) {
  auto opts = std::make_shared<SceneOptions>();
  CLI::App* scene = app.add_subcommand("scene", "Generate settled clutter scenes");
  scene->require_subcommand(1);
  CLI::App* gen = scene->add_subcommand("generate",
                                        "Place 4-8 catalog objects in W, settle them with the "
                                        "physics engine and pick an occluded target");
  gen->add_option("--seed", opts->seed, "Seed of the scene (same seed, same scene)")->required();
  gen->add_option("--kind", opts->kind, "packed (upright) or pile (dropped)")
      ->capture_default_str()
      ->check(CLI::IsMember({"packed", "pile"}));
  gen->add_option("--backend", opts->backend,
                  "Physics engine that settles the scene (default: physics.backend)");
  gen->add_option("--out", opts->out, "Scene JSON to write")->required();
  gen->add_option("--min-objects", opts->min_objects, "Fewest objects")
      ->capture_default_str()
      ->check(CLI::Range(1, 20));
  gen->add_option("--max-objects", opts->max_objects, "Most objects")
      ->capture_default_str()
      ->check(CLI::Range(1, 20));
  gen->add_option("--max-attempts", opts->max_attempts, "Attempts before giving up")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000));
  opts->config.add(gen);
  gen->callback([opts, &global] { run_generate(*opts, global); });
}

}  // namespace nbvgrasp::cli
