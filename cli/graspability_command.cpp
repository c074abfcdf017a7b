// `nbvgrasp graspability`: does any good grasp on the target exist in physics? Per scene, the
// oracle grasps (antipodal on the target's true mesh, sim::sample_oracle_grasps) are executed best
// first on each engine until one succeeds. Writes one JSON line per scene (flushed as it finishes)
// and a summary; docs/ENGINES.md.

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "config_options.hpp"
#include "nbvgrasp/backends/register_backends.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/experiment/backend_comparison.hpp"
#include "nbvgrasp/experiment/oracle_grasps.hpp"
#include "nbvgrasp/physics/scene_generator.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::cli {
namespace {

struct GraspabilityOptions {
  ConfigOptions config;
  int scenes = 10;
  std::uint64_t seed = 1;
  std::string kind = "packed";
  std::vector<std::string> scene_files;
  std::vector<std::string> backends{"ode", "simbody"};
  int max_grasps = 10;
  double settle_time = 0.2;
  std::string out = "graspability.jsonl";
};

void run_graspability(const GraspabilityOptions& o, const GlobalOptions& g) {
  if (o.backends.empty()) throw InputError("--backends: need at least one engine");
  if (o.scene_files.empty() && o.scenes < 1) throw InputError("--scenes: need at least 1");
  if (o.max_grasps < 1) throw InputError("--max-grasps: need at least 1");
  Config config = o.config.load(g);
  config.validate();
  backends::register_builtin_backends();
  const ObjectCatalog catalog = ObjectCatalog::load(g.data_dir + "/objects/catalog.json");
  const robot::PandaModel robot(robot::load_robot_description(g.data_dir + "/robots/panda.yaml"));
  std::ofstream lines(o.out, std::ios::trunc);
  if (!lines) throw InputError(o.out + ": cannot open for writing");

  const int num_scenes = o.scene_files.empty() ? o.scenes : static_cast<int>(o.scene_files.size());
  std::vector<int> graspable(o.backends.size(), 0);
  int all_graspable = 0, without_oracle = 0;
  for (int i = 0; i < num_scenes; ++i) {
    sim::Scene scene;
    if (!o.scene_files.empty()) {
      scene = sim::load_scene(o.scene_files[i], catalog);
    } else {
      sim::SceneGeneratorOptions so;
      so.kind = o.kind;
      so.backend = o.backends[0];
      const sim::SceneGenerator generator(catalog, config, so);
      // Through the scene file format, as compare-backends does: every engine starts from the
      // saved (rounded) poses.
      scene = sim::scene_from_json(sim::scene_to_json(generator.generate(o.seed + i).scene),
                                   "generated scene", catalog);
    }
    sim::OracleGraspOptions oo;
    oo.max_grasps = o.max_grasps;
    oo.seed = scene.seed;
    const std::vector<grasp::Grasp> grasps = sim::sample_oracle_grasps(scene, catalog, -1, oo);
    if (grasps.empty()) ++without_oracle;
    nlohmann::ordered_json j;
    j["scene"] = scene.name;
    j["seed"] = scene.seed;
    j["target"] = scene.objects[scene.target_index].id;
    j["oracle_grasps"] = grasps.size();
    bool all = true;
    for (std::size_t e = 0; e < o.backends.size(); ++e) {
      sim::CompareOptions co;
      co.backends = {o.backends[e]};
      co.settle_time = o.settle_time;
      int first = -1;
      nlohmann::ordered_json outcomes = nlohmann::ordered_json::array();
      for (std::size_t k = 0; k < grasps.size() && first < 0; ++k) {
        const sim::GraspComparison c =
            sim::compare_grasp(scene, catalog, robot, config, grasps[k], co);
        outcomes.push_back(sim::to_string(c.runs[0].outcome.type));
        if (c.runs[0].outcome.success()) first = static_cast<int>(k);
      }
      nlohmann::ordered_json r;
      r["graspable"] = first >= 0;
      r["first_success"] = first;
      r["tried"] = outcomes;
      j["engines"][o.backends[e]] = r;
      if (first >= 0) ++graspable[e];
      all = all && first >= 0;
    }
    if (all) ++all_graspable;
    lines << j.dump() << "\n" << std::flush;
    if (!g.json)
      std::cerr << "graspability: scene " << i + 1 << "/" << num_scenes << " " << j.dump() << "\n";
  }
  nlohmann::ordered_json summary;
  summary["scenes"] = num_scenes;
  summary["scenes_without_oracle_grasps"] = without_oracle;
  for (std::size_t e = 0; e < o.backends.size(); ++e)
    summary["graspable"][o.backends[e]] = graspable[e];
  summary["graspable_on_every_engine"] = all_graspable;
  std::cout << summary.dump() << "\n";
}

}  // namespace

void register_graspability_command(CLI::App& app, const GlobalOptions& global) {
  auto opts = std::make_shared<GraspabilityOptions>();
  CLI::App* cmd = app.add_subcommand(
      "graspability",
      "Per scene: execute the target's oracle grasps (antipodal on its true mesh) on each engine "
      "until one succeeds; JSON line per scene, summary on stdout");
  opts->config.add(cmd);
  cmd->add_option("--scenes", opts->scenes, "Number of generated scenes")->capture_default_str();
  cmd->add_option("--seed", opts->seed, "Seed of the first generated scene (scene i uses seed + i)")
      ->capture_default_str();
  cmd->add_option("--kind", opts->kind, "Generated scene kind: packed or pile")
      ->capture_default_str();
  cmd->add_option("--scene", opts->scene_files, "Use these scene files instead (repeatable)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--backends", opts->backends, "Engines to try the grasps on")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--max-grasps", opts->max_grasps, "Oracle grasps tried per scene, best first")
      ->capture_default_str();
  cmd->add_option("--settle", opts->settle_time,
                  "Seconds each engine lets the loaded scene settle before a grasp")
      ->capture_default_str();
  cmd->add_option("--out", opts->out, "JSON lines, one per scene")->capture_default_str();
  cmd->callback([opts, &global] { run_graspability(*opts, global); });
}

}  // namespace nbvgrasp::cli
