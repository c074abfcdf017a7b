// `nbvgrasp grasp-data featurize`: a grasp dataset's features recomputed by this build, without
// executing a grasp again (the labels do not depend on the features).

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "grasp_data_internal.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/experiment/grasp_data.hpp"
#include "nbvgrasp/grasp/grasp_dataset.hpp"
#include "nbvgrasp/grasp/grasp_features.hpp"
#include "nbvgrasp/grasp/learned_detector.hpp"
#include "nbvgrasp/records/results_file.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::experiment {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// One scene's consecutive lines of a label file: the map fused again, the candidates found again.
void featurize_block(const GraspDataSpec& spec, const ObjectCatalog& catalog,
                     const std::string& in_dir, const std::vector<std::string>& old_names,
                     const std::string& file, std::size_t first_line, std::vector<json>* lines) {
  const json& head = lines->front();
  const std::string name = head.at("scene").get<std::string>();
  const std::string scene_path = in_dir + "/scenes/" + name + ".json";
  if (!fs::exists(scene_path))
    throw InputError(scene_path + ": missing (the labels of " + file + " need their scene file)");
  const sim::Scene scene = sim::load_scene(scene_path, catalog);
  // The views drawn again from the scene's seed (the stored ones are rounded through JSON): the
  // same spec gives the same ones.
  const std::vector<Pose> views =
      detail::label_views(spec, name, head.at("scene_seed").get<std::uint64_t>());
  if (detail::views_array(views) != head.at("views"))
    throw InputError(file + ":" + std::to_string(first_line) + ": the views of scene " + name +
                     " are not those of the spec " + spec.source +
                     " (featurize with the spec the data was generated from)");
  const perception::TsdfVolume tsdf = detail::fuse_label_views(scene, catalog, spec.base, views);
  grasp::LearnedDetector detector(grasp::learned_detector_options(spec.base.grasp));
  const std::vector<grasp::GraspCandidate> candidates = detector.candidates(tsdf, false);
  const std::vector<std::string>& names = grasp::grasp_feature_names();
  for (std::size_t n = 0; n < lines->size(); ++n) {
    json& line = (*lines)[n];
    const std::string where = file + ":" + std::to_string(first_line + n);
    const std::size_t ci = line.at("candidate").get<std::size_t>();
    if (ci >= candidates.size())
      throw InputError(
          where + ": candidate " + std::to_string(ci) + " of scene " + name +
          " does not exist in this build's map (" + std::to_string(candidates.size()) +
          " candidates); the data came from another map or sampler: generate it again");
    const grasp::GraspCandidate& c = candidates[ci];
    if (detail::pose_array(c.grasp.pose) != line.at("grasp").at("pose") ||
        json(c.grasp.width) != line.at("grasp").at("width"))
      throw InputError(where + ": candidate " + std::to_string(ci) + " of scene " + name +
                       " is another grasp in this build's map; the data came from another map or "
                       "sampler: generate it again");
    const json& old_values = line.at("features");
    if (!old_values.is_array() || old_values.size() != old_names.size())
      throw InputError(where + ": 'features' must hold " + std::to_string(old_names.size()) +
                       " values (dataset.json's feature_names)");
    for (std::size_t k = 0; k < old_names.size(); ++k) {
      const auto it = std::find(names.begin(), names.end(), old_names[k]);
      if (it == names.end()) continue;  // a feature this build no longer computes
      const float now = c.features[static_cast<std::size_t>(it - names.begin())];
      if (!(old_values[k].is_number() && old_values[k].get<double>() == static_cast<double>(now)))
        throw InputError(where + ": feature '" + old_names[k] + "' is " + old_values[k].dump() +
                         " in the data but " + std::to_string(now) +
                         " in this build; only new features can be added this way: generate the "
                         "data again");
    }
    json features = json::array();
    for (float v : c.features) features.push_back(static_cast<double>(v));
    line["features"] = std::move(features);
  }
}

}  // namespace

GraspFeaturizeSummary featurize_grasp_data(const GraspDataSpec& spec, const ObjectCatalog& catalog,
                                           const std::string& in_dir, const std::string& out_dir) {
  if (in_dir.empty() || out_dir.empty())
    throw InputError("grasp-data featurize: needs an input and an output directory");
  if (fs::exists(out_dir) && fs::equivalent(in_dir, out_dir))
    throw InputError("grasp-data featurize: write to a new directory, not into " + in_dir);
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<std::string> old_names = grasp::read_grasp_dataset_feature_names(in_dir);
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(in_dir))
    if (e.path().extension() == ".jsonl") files.push_back(e.path().filename().string());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw InputError(in_dir + ": no label file (*.jsonl)");

  fs::create_directories(out_dir + "/scenes");
  if (fs::exists(out_dir + "/dataset.json"))
    throw InputError(out_dir + "/dataset.json: exists; featurize into a new directory");
  GraspFeaturizeSummary summary;
  for (const auto& e : fs::directory_iterator(in_dir + "/scenes"))
    fs::copy_file(e.path(), out_dir + "/scenes/" + e.path().filename().string(),
                  fs::copy_options::overwrite_existing);
  for (const std::string& name : files) {
    const std::string in_file = in_dir + "/" + name;
    const records::ResultsFile labels = records::read_results_file(in_file);
    if (labels.torn_tail)
      throw InputError(in_file +
                       ": its last line is torn; finish the run (`grasp-data generate` "
                       "resumes) before featurizing");
    const std::string out_file = out_dir + "/" + name;
    const std::string tmp = out_file + ".tmp";
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw InputError(tmp + ": cannot be written");
    std::vector<json> block;
    std::size_t block_first = 1;
    auto flush = [&]() {
      if (block.empty()) return;
      featurize_block(spec, catalog, in_dir, old_names, in_file, block_first, &block);
      for (const json& line : block)
        out << line.dump(-1, ' ', false, json::error_handler_t::replace) << "\n";
      summary.labels += block.size();
      ++summary.scenes;
      block.clear();
    };
    // read_results_file keeps only the valid JSON lines (blank ones skipped; an invalid one is an
    // error naming its line), so the numbers below count records.
    for (std::size_t k = 0; k < labels.lines.size(); ++k) {
      json line = json::parse(labels.lines[k]);
      if (!block.empty() && line.value("scene", "") != block.front().value("scene", "")) flush();
      if (block.empty()) block_first = k + 1;
      block.push_back(std::move(line));
    }
    flush();
    out.close();
    if (!out) throw InputError(tmp + ": could not be written completely");
    fs::rename(tmp, out_file);
    summary.outputs.push_back(out_file);
  }
  std::ofstream m(out_dir + "/dataset.json");
  m << detail::dataset_manifest().dump(2) << "\n";
  summary.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace nbvgrasp::experiment
