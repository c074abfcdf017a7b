// nbvgrasp eval: reconstruction quality of a recorded map against the scene's ground truth
// (docs/EVALUATION.md).
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "config_options.hpp"
#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/npy.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/eval/ground_truth.hpp"
#include "nbvgrasp/eval/reconstruction_metrics.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::cli {
namespace {

namespace fs = std::filesystem;

struct EvalOptions {
  std::string scene;
  std::string map;
  std::string prefix;  // empty: the one <prefix>_tsdf.npy in the map directory
  ConfigOptions config;
  std::string catalog;
  std::string meshes = "render";
  int target_label = 0;
  std::string out;
};

const std::string kTsdfSuffix = "_tsdf.npy";

std::string find_prefix(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw InputError(dir + ": not a directory (--map)");
  std::vector<std::string> prefixes;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.size() > kTsdfSuffix.size() &&
        name.compare(name.size() - kTsdfSuffix.size(), kTsdfSuffix.size(), kTsdfSuffix) == 0)
      prefixes.push_back(name.substr(0, name.size() - kTsdfSuffix.size()));
  }
  std::sort(prefixes.begin(), prefixes.end());
  if (prefixes.empty())
    throw InputError(dir + ": no <prefix>_tsdf.npy found (write maps with TsdfVolume::write_npy)");
  if (prefixes.size() > 1) {
    std::string list;
    for (const auto& p : prefixes) list += (list.empty() ? "" : ", ") + p;
    throw InputError(dir + ": several maps (" + list + "); choose one with --prefix");
  }
  return prefixes.front();
}

template <class T>
std::vector<T> read_grid(const std::string& path, int n) {
  std::vector<std::size_t> shape;
  std::vector<T> data = read_npy<T>(path, &shape);
  const std::size_t un = static_cast<std::size_t>(n);
  if (shape != std::vector<std::size_t>{un, un, un}) {
    std::string got;
    for (const std::size_t s : shape) got += (got.empty() ? "" : ", ") + std::to_string(s);
    throw InputError(path + ": shape (" + got + ") does not match the configured grid (" +
                     std::to_string(n) + ", " + std::to_string(n) + ", " + std::to_string(n) +
                     "); set tsdf.resolution with --set");
  }
  return data;
}

void run_eval(const EvalOptions& o, const GlobalOptions& g) {
  Config config = o.config.load(g);
  config.validate();
  if (o.meshes != "render" && o.meshes != "collision")
    throw InputError("--meshes: expected render or collision, got '" + o.meshes + "'");

  const ObjectCatalog catalog =
      ObjectCatalog::load(o.catalog.empty() ? g.data_dir + "/objects/catalog.json" : o.catalog);
  const sim::Scene scene = sim::load_scene(o.scene, catalog);
  if (scene.target_index < 0)
    throw InputError(o.scene + ": target_index: the scene has no target to evaluate");

  const GridSpec grid = config.grid();
  const double truncation = config.tsdf.truncation_voxels * grid.voxel_size();
  const std::string prefix = o.prefix.empty() ? find_prefix(o.map) : o.prefix;
  const std::string base = (fs::path(o.map) / prefix).string();
  const std::vector<float> tsdf = read_grid<float>(base + "_tsdf.npy", grid.resolution());
  const std::vector<float> weights = read_grid<float>(base + "_weight.npy", grid.resolution());
  std::vector<std::int32_t> labels;
  const bool has_labels = fs::exists(base + "_labels.npy");
  if (has_labels) labels = read_grid<std::int32_t>(base + "_labels.npy", grid.resolution());

  std::vector<eval::PosedMesh> posed;
  for (const auto& object : scene.objects)
    posed.push_back({o.meshes == "render" ? &catalog.render_mesh(object.id)
                                          : &catalog.collision_mesh(object.id),
                     object.T_world_object});
  eval::GroundTruthOptions gt_options;
  gt_options.sdf_band = std::max(gt_options.sdf_band, truncation);
  const eval::GroundTruthVolume truth =
      eval::compute_ground_truth(eval::SceneGeometry(posed), grid, gt_options);

  eval::MapArrays map;
  map.tsdf = &tsdf;
  map.weights = &weights;
  map.truncation = truncation;
  map.labels = has_labels ? &labels : nullptr;
  map.target_label = o.target_label;
  const eval::ReconstructionMetrics m =
      eval::evaluate_reconstruction(truth, scene.target_index, map);

  nlohmann::ordered_json j;
  j["scene"] = o.scene;
  j["map"] = base;
  j["target_index"] = scene.target_index;
  j["target_class"] = scene.target_class;
  j["meshes"] = o.meshes;
  j["metrics"] = nlohmann::ordered_json::parse(m.to_json());
  if (!o.out.empty()) {
    std::ofstream out(o.out, std::ios::binary | std::ios::trunc);
    out << j.dump(2) << "\n";
    if (!out) throw InputError(o.out + ": cannot write");
  }
  if (g.json) {
    std::cout << j.dump() << "\n";
    return;
  }
  std::cout << "map " << base << " against " << o.scene << " (target " << scene.target_index << ": "
            << scene.objects[static_cast<std::size_t>(scene.target_index)].id << ")\n"
            << "  target coverage   " << m.target_coverage << "  (" << m.target_surface_observed
            << " / " << m.target_surface_voxels << " surface voxels)\n"
            << "  scene coverage    " << m.scene_coverage << "\n"
            << "  TSDF RMSE         " << m.tsdf_rmse_voxels << " voxels over "
            << m.tsdf_error_voxels << " band voxels\n"
            << "  occupancy IoU     " << m.occupancy_iou
            << "  (observed voxels only: " << m.observed_occupancy_iou << ")\n";
  if (has_labels)
    std::cout << "  semantic          precision " << m.semantic_precision << ", recall "
              << m.semantic_recall << " (" << m.labelled_voxels << " labelled voxels)\n"
              << "  B_t contains target box: " << (m.box_contains_target ? "yes" : "no")
              << " (within one voxel: " << (m.box_contains_target_within_voxel ? "yes" : "no")
              << "), box IoU " << m.box_iou << "\n";
  else
    std::cout << "  semantic          no " << prefix << "_labels.npy: skipped\n";
}

}  // namespace

void register_eval_command(CLI::App& app, const GlobalOptions& global) {
  auto opts = std::make_shared<EvalOptions>();
  CLI::App* cmd = app.add_subcommand(
      "eval",
      "Reconstruction quality of a recorded map (TSDF .npy) against the scene's ground truth");
  cmd->add_option("--scene", opts->scene, "Scene JSON file (docs/SCENES.md)")->required();
  cmd->add_option(
         "--map", opts->map,
         "Map directory: <prefix>_tsdf.npy, <prefix>_weight.npy, optional <prefix>_labels.npy")
      ->required();
  cmd->add_option("--prefix", opts->prefix,
                  "File prefix of the map (default: the only one in --map)");
  opts->config.add(cmd);  // the grid and the truncation distance come from it
  cmd->add_option("--catalog", opts->catalog,
                  "catalog.json (default: <data>/objects/catalog.json)");
  cmd->add_option("--meshes", opts->meshes, "Ground-truth meshes: render | collision")
      ->capture_default_str();
  cmd->add_option("--target-label", opts->target_label,
                  "Semantic label id of the target (0: every labelled voxel)")
      ->capture_default_str();
  cmd->add_option("--out", opts->out, "Also write the result as JSON to this file");
  cmd->callback([opts, &global] { run_eval(*opts, global); });
}

}  // namespace nbvgrasp::cli
