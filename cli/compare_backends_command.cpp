// `nbvgrasp compare-backends`: the same planned grasps executed on two physics engines
// (docs/ENGINES.md). Per scene: generate and settle (or load), save once, load back, plan grasps on
// the target from fixed views, execute each on every engine from identical initial states. Writes
// one JSON line per grasp (flushed as it finishes), summary.json and summary.md.

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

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
#include "text_output.hpp"

namespace nbvgrasp::cli {
namespace {

struct CompareCliOptions {
  ConfigOptions config;
  int scenes = 2;
  std::uint64_t seed = 0;
  int grasps_per_scene = 3;
  int views = 4;
  std::string out = "compare-backends";
  std::vector<std::string> backends{"ode", "simbody"};
  std::vector<std::string> scene_files;
  double settle_time = 0.2;
  std::string grasps = "detector";  // detector | oracle
};

std::string scene_file_name(int index) {
  std::ostringstream s;
  s << "scene_" << std::setw(3) << std::setfill('0') << index << ".json";
  return s.str();
}

void run_compare(const CompareCliOptions& o, const GlobalOptions& g) {
  if (o.backends.size() != 2)
    throw InputError("--backends: need exactly two engines, got " +
                     std::to_string(o.backends.size()));
  if (o.backends[0] == o.backends[1]) throw InputError("--backends: the two engines must differ");
  if (o.scene_files.empty() && o.scenes < 1) throw InputError("--scenes: need at least 1");
  if (o.grasps_per_scene < 1) throw InputError("--grasps-per-scene: need at least 1");
  if (o.grasps != "detector" && o.grasps != "oracle")
    throw InputError("--grasps: expected detector or oracle, got '" + o.grasps + "'");
  Config config = o.config.load(g);
  config.validate();
  backends::register_builtin_backends();
  for (const auto& b : o.backends) {
    const auto names = sim::backend_names();
    if (std::find(names.begin(), names.end(), b) == names.end()) {
      std::string known;
      for (const auto& n : names) known += (known.empty() ? "" : ", ") + n;
      throw NotFoundError("--backends: unknown physics backend '" + b +
                          "'; known backends: " + known);
    }
  }
  const ObjectCatalog catalog = ObjectCatalog::load(g.data_dir + "/objects/catalog.json");
  const robot::PandaModel robot(robot::load_robot_description(g.data_dir + "/robots/panda.yaml"));

  const std::filesystem::path out(o.out);
  std::filesystem::create_directories(out / "scenes");
  const std::filesystem::path lines_path = out / "comparisons.jsonl";
  std::ofstream lines(lines_path, std::ios::trunc);
  if (!lines) throw InputError(lines_path.string() + ": cannot open for writing");

  sim::CompareOptions compare;
  compare.backends = o.backends;
  compare.settle_time = o.settle_time;
  const std::vector<Pose> views = sim::planning_views(config, o.views);
  std::vector<sim::GraspComparison> all;
  int scenes_without_grasps = 0;
  const int num_scenes = o.scene_files.empty() ? o.scenes : static_cast<int>(o.scene_files.size());
  for (int i = 0; i < num_scenes; ++i) {
    sim::Scene source;
    if (!o.scene_files.empty()) {
      source = sim::load_scene(o.scene_files[i], catalog);
    } else {
      // Generated and settled by the first engine, then saved; both engines load the saved file.
      sim::SceneGeneratorOptions so;
      so.backend = o.backends[0];
      const sim::SceneGenerator generator(catalog, config, so);
      source = generator.generate(o.seed + static_cast<std::uint64_t>(i)).scene;
    }
    // Saved once; every engine loads this file.
    const std::filesystem::path scene_path = out / "scenes" / scene_file_name(i);
    sim::save_scene(scene_path.string(), source);
    const sim::Scene scene = sim::load_scene(scene_path.string(), catalog);
    std::vector<grasp::Grasp> grasps;
    if (o.grasps == "oracle") {
      sim::OracleGraspOptions oo;
      oo.max_grasps = o.grasps_per_scene;
      oo.seed = scene.seed;
      grasps = sim::sample_oracle_grasps(scene, catalog, scene.target_index, oo);
    } else {
      grasps = sim::plan_target_grasps(scene, catalog, config, views, o.grasps_per_scene);
    }
    if (!g.json)
      std::cerr << "compare-backends: scene " << i + 1 << "/" << num_scenes << " (" << scene.name
                << "), target '" << scene.target_class << "': " << grasps.size() << " grasps\n";
    if (grasps.empty()) ++scenes_without_grasps;
    for (std::size_t k = 0; k < grasps.size(); ++k) {
      sim::GraspComparison c =
          sim::compare_grasp(scene, catalog, robot, config, grasps[k], compare);
      c.scene_index = i;
      c.scene_file = scene_path.string();
      c.grasp_index = static_cast<int>(k);
      lines << sim::comparison_to_json(c) << "\n" << std::flush;
      if (!g.json) {
        std::cerr << "  grasp " << k + 1 << "/" << grasps.size() << " (q " << std::fixed
                  << std::setprecision(2) << grasps[k].quality << "):";
        for (const auto& r : c.runs)
          std::cerr << " " << r.backend << " " << sim::to_string(r.outcome.type) << " ("
                    << std::setprecision(2) << r.wall_time << " s)";
        std::cerr << "\n";
      }
      all.push_back(std::move(c));
    }
  }
  const sim::ComparisonSummary summary = sim::summarize_comparisons(all);
  std::string summary_json = sim::summary_to_json(summary);
  // The run's shape next to the statistics.
  summary_json.pop_back();
  summary_json += ",\"scenes\":" + std::to_string(num_scenes) +
                  ",\"scenes_without_grasps\":" + std::to_string(scenes_without_grasps) + "}";
  write_text(out / "summary.json", summary_json + "\n");
  const std::string md = sim::summary_to_markdown(summary);
  write_text(out / "summary.md", md);
  if (g.json) {
    std::cout << summary_json << "\n";
  } else {
    std::cout << md << "\n"
              << num_scenes << " scenes (" << scenes_without_grasps << " without a valid grasp); "
              << "records in " << lines_path.string() << "\n";
  }
}

}  // namespace

void register_compare_backends_command(CLI::App& app, const GlobalOptions& global) {
  auto opts = std::make_shared<CompareCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "compare-backends",
      "Execute the same planned grasps on two physics engines and compare outcomes");
  opts->config.add(cmd);
  cmd->add_option("--scenes", opts->scenes, "Number of generated scenes")->capture_default_str();
  cmd->add_option("--seed", opts->seed, "Seed of the first generated scene (scene i uses seed + i)")
      ->capture_default_str();
  cmd->add_option("--grasps-per-scene", opts->grasps_per_scene,
                  "Best planned grasps on the target executed per scene")
      ->capture_default_str();
  cmd->add_option("--views", opts->views, "Fixed views grasps are planned from")
      ->capture_default_str();
  cmd->add_option("--out", opts->out,
                  "Output directory (comparisons.jsonl, summary.json, summary.md, scenes/)")
      ->capture_default_str();
  cmd->add_option("--backends", opts->backends, "The two engines to compare")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--scene", opts->scene_files,
                  "Use these scene files instead of generated scenes (repeatable)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--grasps", opts->grasps,
                  "Where the grasps come from: detector (planned on a TSDF fused from the fixed "
                  "views) or oracle (antipodal grasps on the target's true mesh, docs/ENGINES.md)")
      ->capture_default_str();
  cmd->add_option("--settle", opts->settle_time,
                  "Seconds each engine lets the loaded scene settle before a grasp")
      ->capture_default_str();
  cmd->callback([opts, &global] { run_compare(*opts, global); });
}

}  // namespace nbvgrasp::cli
