#include "nbvgrasp/experiment/grasp_data.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>

#include <unistd.h>
#include <yaml-cpp/yaml.h>
#include <nlohmann/json.hpp>

#include "grasp_data_internal.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/core/rng.hpp"
#include "nbvgrasp/eval/ground_truth.hpp"
#include "nbvgrasp/grasp/grasp_dataset.hpp"
#include "nbvgrasp/grasp/grasp_quality_model.hpp"
#include "nbvgrasp/grasp/learned_detector.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"
#include "nbvgrasp/physics/grasp_executor.hpp"
#include "nbvgrasp/physics/physics_backend.hpp"
#include "nbvgrasp/physics/scene_generator.hpp"
#include "nbvgrasp/records/results_file.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/rgbd_renderer.hpp"
#include "nbvgrasp/sim/scene.hpp"
#include "worker_processes.hpp"

namespace nbvgrasp::experiment {

namespace fs = std::filesystem;
using nlohmann::json;

namespace detail {

json pose_array(const Pose& T) {
  const Eigen::Vector4d q = quat_xyzw(T);
  const Eigen::Vector3d p = T.translation();
  return json::array({p.x(), p.y(), p.z(), q[0], q[1], q[2], q[3]});
}

json views_array(const std::vector<Pose>& views) {
  json out = json::array();
  for (const Pose& T : views) out.push_back(pose_array(T));
  return out;
}

json dataset_manifest() {
  return {{"format", grasp::kGraspDatasetFormat},
          {"version", grasp::kGraspDatasetVersion},
          {"feature_names", grasp::grasp_feature_names()}};
}

perception::TsdfVolume fuse_label_views(const sim::Scene& scene, const ObjectCatalog& catalog,
                                        const Config& config, const std::vector<Pose>& views) {
  const sim::RgbdRenderer renderer(scene, catalog);
  perception::TsdfVolume tsdf(config);
  for (const Pose& T : views) {
    const sim::RgbdFrame frame =
        renderer.render(T, config.camera.intrinsics, config.camera.near, config.camera.far,
                        sim::RenderChannels::kDepthInstance);
    tsdf.integrate(frame.depth, config.camera.intrinsics, T, config.tsdf.max_depth);
  }
  return tsdf;
}

std::vector<Pose> label_views(const GraspDataSpec& spec, const std::string& scene,
                              std::uint64_t seed) {
  if (!spec.recorded.empty()) {
    for (const RecordedViews& r : spec.recorded)
      if (r.scene == scene) return r.views;
    throw InputError(spec.source + ": scene " + scene + " is not among the records of " +
                     spec.views_from);
  }
  const Config& config = spec.base;
  Rng rng = make_rng(seed, "grasp-data-views");
  const int n_views =
      spec.min_views + static_cast<int>(uniform_index(
                           rng, static_cast<std::uint64_t>(spec.max_views - spec.min_views + 1)));
  std::vector<Pose> views;
  for (int k = 0; k < n_views; ++k) {
    const double azimuth = uniform(rng, 0.0, 2.0 * M_PI);
    const double elevation =
        deg_to_rad(uniform(rng, spec.min_elevation_deg, spec.max_elevation_deg));
    views.push_back(hemisphere_view(config.workspace.center(), config.planner.hemisphere_radius,
                                    azimuth, elevation));
  }
  return views;
}

}  // namespace detail

namespace {

using detail::pose_array;

std::string scene_name(const GraspDataSpec& spec, int i) {
  if (!spec.recorded.empty()) return spec.recorded[static_cast<std::size_t>(i)].scene;
  return spec.kinds[static_cast<std::size_t>(i) % spec.kinds.size()] + "-" +
         std::to_string(spec.first_seed + static_cast<std::uint64_t>(i));
}

// The scenes and views of an experiment's records (GraspDataSpec::views_from).
std::vector<RecordedViews> read_recorded_views(const std::string& dir, const std::string& source) {
  if (!fs::is_directory(dir))
    throw ConfigError(source + ": views_from: '" + dir +
                      "' is not a folder (an experiment's --out: scenes/ and *.jsonl records)");
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".jsonl") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw ConfigError(source + ": views_from: no *.jsonl records in " + dir);
  std::vector<RecordedViews> out;
  std::set<std::string> seen;
  for (const std::string& file : files) {
    const records::ResultsFile records = records::read_results_file(file);
    for (std::size_t n = 0; n < records.lines.size(); ++n) {
      const std::string where = file + ":" + std::to_string(n + 1);
      try {
        const json r = json::parse(records.lines[n]);
        RecordedViews v;
        v.scene = r.at("scene").get<std::string>();
        v.seed = r.at("seed").get<std::uint64_t>();
        v.kind = v.scene.substr(0, v.scene.rfind('-'));
        v.target = r.at("target").at("id").get<std::string>();
        for (const json& view : r.at("view_records")) {
          const json& cam = view.at("camera_true");
          const auto p = cam.at("position").get<std::vector<double>>();
          const auto q = cam.at("quaternion").get<std::vector<double>>();
          if (p.size() != 3 || q.size() != 4)
            throw InputError(where + ": camera_true needs a position (3) and a quaternion (4)");
          v.views.push_back(pose_from_xyz_quat(Eigen::Vector3d(p[0], p[1], p[2]),
                                               Eigen::Vector4d(q[0], q[1], q[2], q[3]), where));
        }
        if (v.views.empty()) throw InputError(where + ": the trial has no view");
        if (v.seed >= 1000 && v.seed <= 1099)
          throw ConfigError(where + ": scene " + v.scene + " has seed " + std::to_string(v.seed) +
                            ", one of the evaluation scenes 1000-1099 of the paper's tables; "
                            "grasp data must come from other seeds");
        if (!seen.insert(v.scene).second)
          throw ConfigError(where + ": scene " + v.scene +
                            " appears twice (views_from takes one trial per scene: one policy "
                            "and seed per experiment folder)");
        out.push_back(std::move(v));
      } catch (const json::exception& e) {
        throw InputError(where +
                         ": not a trial record with scene, seed, target.id and "
                         "view_records[].camera_true (" +
                         std::string(e.what()) + ")");
      }
    }
  }
  if (out.empty()) throw ConfigError(source + ": views_from: no trial records in " + dir);
  return out;
}

template <class T>
T read(const YAML::Node& node, const std::string& field, const std::string& source) {
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    throw ConfigError(source + ": field '" + field + "' has the wrong type (value '" +
                      (node.IsScalar() ? node.Scalar() : std::string("<not a scalar>")) + "')");
  }
}

// One scene's labels: JSON lines (no trailing newline after the last) and their counts, so that
// the writer need not parse them again.
struct SceneLabels {
  std::string text;
  std::size_t labels = 0;
  std::size_t positives = 0;
};

// *wall_s: time spent executing grasps (added to).
SceneLabels label_scene(const GraspDataSpec& spec, int index, const ObjectCatalog& catalog,
                        const robot::PandaModel& robot, const GraspDataOptions& options,
                        double* wall_s) {
  const RecordedViews* recorded =
      spec.recorded.empty() ? nullptr : &spec.recorded[static_cast<std::size_t>(index)];
  const std::string name = scene_name(spec, index);
  const std::string kind =
      recorded ? recorded->kind : spec.kinds[static_cast<std::size_t>(index) % spec.kinds.size()];
  const std::uint64_t seed =
      recorded ? recorded->seed : spec.first_seed + static_cast<std::uint64_t>(index);
  const Config& config = spec.base;
  // The scene: generated once (ODE settling) and kept, so every engine labels the same one.
  const std::string scene_path = options.out_dir + "/scenes/" + name + ".json";
  sim::Scene scene;
  if (fs::exists(scene_path)) {
    scene = sim::load_scene(scene_path, catalog);
  } else if (recorded) {
    // The trial's own scene file, kept beside the labels.
    const std::string tmp = scene_path + ".tmp." + std::to_string(::getpid());
    fs::copy_file(spec.views_from + "/scenes/" + name + ".json", tmp,
                  fs::copy_options::overwrite_existing);
    fs::rename(tmp, scene_path);
    scene = sim::load_scene(scene_path, catalog);
  } else {
    sim::SceneGeneratorOptions go;
    go.kind = kind;
    go.min_occlusion = 0.0;  // any object is a grasp target here
    scene = sim::SceneGenerator(catalog, config, go).generate(seed).scene;
    scene.name = name;
    const std::string tmp = scene_path + ".tmp." + std::to_string(::getpid());
    sim::save_scene(tmp, scene);
    fs::rename(tmp, scene_path);
    // Through the file, so that the first engine starts from the same rounded poses as the next.
    scene = sim::load_scene(scene_path, catalog);
  }
  const std::vector<Pose> views = detail::label_views(spec, name, seed);
  const perception::TsdfVolume tsdf = detail::fuse_label_views(scene, catalog, config, views);
  const grasp::LearnedDetectorOptions lo = grasp::learned_detector_options(config.grasp);
  const std::shared_ptr<const grasp::GraspQualityModel> selector =
      spec.selection_model.empty() ? nullptr
                                   : grasp::load_shared_grasp_quality_model(spec.selection_model);
  grasp::LearnedDetector detector(lo, selector);  // throws when its features are not this build's
  const std::vector<grasp::GraspCandidate> candidates = detector.candidates(tsdf);

  // The object each grasp is meant for: the one nearest to both planned contacts.
  std::vector<std::unique_ptr<eval::MeshQuery>> meshes;
  for (const sim::SceneObject& o : scene.objects)
    meshes.push_back(std::make_unique<eval::MeshQuery>(catalog.collision_mesh(o.id)));
  // Candidate i's (object index, summed contact distance), computed once: the target filter, the
  // selection and the label line each ask for it.
  std::vector<std::optional<std::pair<int, double>>> intended(candidates.size());
  auto intended_object = [&](std::size_t i) {
    if (!intended[i]) {
      int best = -1;
      double best_d = 1e300;
      const auto contacts = candidates[i].grasp.contacts();
      for (std::size_t k = 0; k < scene.objects.size(); ++k) {
        const Pose inv = scene.objects[k].T_world_object.inverse();
        const double d =
            meshes[k]->distance(inv * contacts[0]) + meshes[k]->distance(inv * contacts[1]);
        if (d < best_d) {
          best_d = d;
          best = static_cast<int>(k);
        }
      }
      intended[i] = std::make_pair(best, best_d);
    }
    return *intended[i];
  };

  Rng pick = make_rng(seed, "grasp-data-grasps");
  const std::size_t want = static_cast<std::size_t>(spec.grasps_per_scene);
  // The candidates the draw is among: all, or (target_only) those meant for the trial's target.
  std::vector<std::size_t> pool;
  for (std::size_t i = 0; i < candidates.size(); ++i)
    if (!spec.target_only ||
        scene.objects[static_cast<std::size_t>(intended_object(i).first)].id == recorded->target)
      pool.push_back(i);
  std::vector<std::size_t> chosen;
  std::vector<double> selection_q;
  if (!selector) {
    // Half of the grasps among the analytic detector's accepted lines (rare, and the ones a trial
    // executes today), half among the others; each half a seeded uniform draw.
    std::vector<std::size_t> accepted, others;
    for (std::size_t i : pool)
      (candidates[i].analytic_quality > 0.0 ? accepted : others).push_back(i);
    auto draw = [&pick](std::vector<std::size_t>* pool, std::size_t n) {
      std::vector<std::size_t> out;
      for (std::size_t k = 0; k < n && !pool->empty(); ++k) {
        const std::size_t j = uniform_index(pick, pool->size());
        out.push_back((*pool)[j]);
        (*pool)[j] = pool->back();
        pool->pop_back();
      }
      return out;
    };
    chosen = draw(&accepted, want / 2);
    for (std::size_t i : draw(&others, want - chosen.size())) chosen.push_back(i);
    if (chosen.size() < want)
      for (std::size_t i : draw(&accepted, want - chosen.size())) chosen.push_back(i);
  } else {
    selection_q = grasp::predict_candidate_quality(*selector, candidates);
    std::vector<double> q;
    std::vector<int> object_of(pool.size(), -1);
    for (std::size_t p = 0; p < pool.size(); ++p) {
      q.push_back(selection_q[pool[p]]);
      if (q.back() >= spec.selection_min_quality) object_of[p] = intended_object(pool[p]).first;
    }
    for (std::size_t p : choose_grasps_per_object(q, object_of, spec.selection_min_quality,
                                                  scene.objects.size(), want, &pick))
      chosen.push_back(pool[p]);
  }
  std::sort(chosen.begin(), chosen.end());

  const json views_json = detail::views_array(views);
  SceneLabels out;
  std::string& text = out.text;
  for (std::size_t n = 0; n < chosen.size(); ++n) {
    const std::size_t ci = chosen[n];
    const grasp::GraspCandidate& c = candidates[ci];
    const auto [target, distance] = intended_object(ci);
    const auto t0 = std::chrono::steady_clock::now();
    const sim::GraspOutcome outcome = execute_grasp_from_pregrasp(scene, catalog, robot, config,
                                                                  options.backend, c.grasp, target);
    *wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    json features = json::array();
    for (float v : c.features) features.push_back(static_cast<double>(v));
    json line = {{"scene", name},
                 {"scene_seed", seed},
                 {"kind", kind},
                 {"engine", options.backend},
                 {"candidate", ci},
                 {"views", views_json},
                 {"grasp", {{"pose", pose_array(c.grasp.pose)}, {"width", c.grasp.width}}},
                 {"object", scene.objects[static_cast<std::size_t>(target)].id},
                 {"object_index", target},
                 {"object_distance", distance},
                 {"outcome", sim::to_string(outcome.type)},
                 {"label", outcome.success() ? 1 : 0},
                 {"message", outcome.message},
                 {"features", features},
                 {"analytic_quality", c.analytic_quality},
                 {"analytic_rejection", grasp::to_string(c.analytic_rejection)},
                 // Resume needs to know where a scene's block ends (a torn block is redone).
                 {"last_of_scene", n + 1 == chosen.size()}};
    if (recorded) line["trial_target"] = recorded->target;
    if (selector) {  // uniform lines keep the bytes of the datasets before this field
      line["selection"] = "model";
      line["selection_quality"] = selection_q[ci];
    }
    if (!text.empty()) text += '\n';
    text += line.dump(-1, ' ', false, json::error_handler_t::replace);
    ++out.labels;
    if (outcome.success()) ++out.positives;
  }
  return out;
}

}  // namespace

std::vector<std::size_t> choose_grasps_per_object(const std::vector<double>& q,
                                                  const std::vector<int>& object_of,
                                                  double min_quality, std::size_t object_count,
                                                  std::size_t want, Rng* rng) {
  if (object_of.size() != q.size())
    throw InputError("choose_grasps_per_object: " + std::to_string(q.size()) + " scores but " +
                     std::to_string(object_of.size()) + " objects");
  std::vector<std::vector<std::size_t>> pools(object_count);
  std::vector<std::size_t> rest;
  for (std::size_t i = 0; i < q.size(); ++i) {
    if (!(q[i] >= min_quality)) {
      rest.push_back(i);
      continue;
    }
    if (object_of[i] < 0 || static_cast<std::size_t>(object_of[i]) >= object_count)
      throw InputError("choose_grasps_per_object: candidate " + std::to_string(i) + " has object " +
                       std::to_string(object_of[i]) + ", expected 0.." +
                       std::to_string(object_count) + " (exclusive)");
    pools[static_cast<std::size_t>(object_of[i])].push_back(i);
  }
  auto take = [](std::vector<std::size_t>* pool, std::size_t j) {
    const std::size_t i = (*pool)[j];
    (*pool)[j] = pool->back();
    pool->pop_back();
    return i;
  };
  std::vector<std::size_t> chosen;
  for (bool first = true; chosen.size() < want; first = false) {
    bool any = false;
    for (std::vector<std::size_t>& pool : pools) {
      if (pool.empty() || chosen.size() == want) continue;
      any = true;
      std::size_t j = 0;
      if (first) {  // the argmax, the lowest index among ties (a pool is in index order)
        for (std::size_t k = 1; k < pool.size(); ++k)
          if (q[pool[k]] > q[pool[j]]) j = k;
      } else {
        j = uniform_index(*rng, pool.size());
      }
      chosen.push_back(take(&pool, j));
    }
    if (!any) break;
  }
  while (chosen.size() < want && !rest.empty())
    chosen.push_back(take(&rest, uniform_index(*rng, rest.size())));
  return chosen;
}

sim::GraspOutcome execute_grasp_from_pregrasp(const sim::Scene& scene, const ObjectCatalog& catalog,
                                              const robot::PandaModel& robot, const Config& config,
                                              const std::string& backend_name,
                                              const grasp::Grasp& grasp, int object_index) {
  sim::GraspExecutorOptions eo;
  eo.start_at_pregrasp = true;
  const sim::GraspExecutor executor(robot, config.execution, eo);
  sim::BackendSetup setup;
  setup.scene = &scene;
  setup.catalog = &catalog;
  setup.robot = &robot;
  setup.physics = config.physics;
  setup.initial_joints = robot.ready();
  setup.initial_gripper_width =
      std::min(robot.description().hand.max_width, grasp.width + eo.opening_margin);
  try {
    auto backend = sim::make_backend(backend_name, setup);
    return executor.execute(*backend, grasp.pose, grasp.width, object_index);
  } catch (const PhysicsError& e) {
    sim::GraspOutcome outcome;
    outcome.type = sim::GraspOutcomeType::kPhysicsError;
    outcome.message = e.what();
    return outcome;
  }
}

GraspDataSpec parse_grasp_data_spec(const std::string& yaml_text, const std::string& source,
                                    const std::string& data_dir) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw ConfigError(source + ": not valid YAML: " + e.what());
  }
  if (!root.IsMap()) throw ConfigError(source + ": expected a mapping of grasp-data fields");
  static const std::set<std::string> known = {
      "name",        "kinds",         "first_seed",       "scenes",
      "views",       "elevation_deg", "grasps_per_scene", "overrides",
      "description", "selection",     "views_from",       "target_only"};
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>();
    if (!known.count(key))
      throw ConfigError(source + ": unknown field '" + key +
                        "' (expected name, kinds, first_seed, scenes, views, elevation_deg, "
                        "grasps_per_scene, selection, views_from, target_only, overrides)");
  }
  if (root["views_from"])
    for (const char* key : {"kinds", "first_seed", "scenes", "views", "elevation_deg"})
      if (root[key])
        throw ConfigError(source + ": '" + key +
                          "' does not apply with views_from (the trial records give the scenes "
                          "and views)");
  GraspDataSpec s;
  s.source = source;
  if (root["name"]) s.name = read<std::string>(root["name"], "name", source);
  if (s.name.empty() || s.name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVW"
                                                 "XYZ0123456789-_.") != std::string::npos)
    throw ConfigError(source + ": name '" + s.name + "' must be letters, digits, '-', '_', '.'");
  if (root["kinds"]) {
    s.kinds.clear();
    for (const auto& k : root["kinds"]) s.kinds.push_back(read<std::string>(k, "kinds", source));
  }
  if (s.kinds.empty()) throw ConfigError(source + ": kinds must list packed and/or pile");
  for (const std::string& k : s.kinds)
    if (k != "packed" && k != "pile")
      throw ConfigError(source + ": kinds: '" + k + "' is not packed or pile");
  if (root["first_seed"])
    s.first_seed = read<std::uint64_t>(root["first_seed"], "first_seed", source);
  if (root["scenes"]) s.scene_count = read<int>(root["scenes"], "scenes", source);
  if (s.scene_count < 1) throw ConfigError(source + ": scenes must be >= 1");
  if (const YAML::Node& v = root["views"]) {
    if (v["min"]) s.min_views = read<int>(v["min"], "views.min", source);
    if (v["max"]) s.max_views = read<int>(v["max"], "views.max", source);
  }
  if (!(s.min_views >= 1 && s.max_views >= s.min_views && s.max_views <= 50))
    throw ConfigError(source + ": views need 1 <= min <= max <= 50");
  if (const YAML::Node& e = root["elevation_deg"]) {
    if (e["min"]) s.min_elevation_deg = read<double>(e["min"], "elevation_deg.min", source);
    if (e["max"]) s.max_elevation_deg = read<double>(e["max"], "elevation_deg.max", source);
  }
  if (!(s.min_elevation_deg >= 0 && s.max_elevation_deg <= 90 &&
        s.min_elevation_deg <= s.max_elevation_deg))
    throw ConfigError(source + ": elevation_deg needs 0 <= min <= max <= 90");
  if (root["grasps_per_scene"])
    s.grasps_per_scene = read<int>(root["grasps_per_scene"], "grasps_per_scene", source);
  if (s.grasps_per_scene < 1) throw ConfigError(source + ": grasps_per_scene must be >= 1");
  if (const YAML::Node& sel = root["selection"]) {
    if (!sel.IsMap() || !sel["model"])
      throw ConfigError(source + ": selection needs {model: <quality model file>, min_quality: q}");
    for (const auto& kv : sel) {
      const std::string key = kv.first.as<std::string>();
      if (key != "model" && key != "min_quality")
        throw ConfigError(source + ": selection: unknown field '" + key +
                          "' (expected model, min_quality)");
    }
    fs::path model = read<std::string>(sel["model"], "selection.model", source);
    if (model.is_relative()) model = fs::path(source).parent_path() / model;
    s.selection_model = model.lexically_normal().string();
    if (sel["min_quality"])
      s.selection_min_quality = read<double>(sel["min_quality"], "selection.min_quality", source);
    if (!(s.selection_min_quality >= 0.0 && s.selection_min_quality <= 1.0))
      throw ConfigError(source + ": selection.min_quality must lie in [0, 1] (value " +
                        std::to_string(s.selection_min_quality) + ")");
  }
  if (root["target_only"]) {
    s.target_only = read<bool>(root["target_only"], "target_only", source);
    if (s.target_only && !root["views_from"])
      throw ConfigError(source +
                        ": target_only needs views_from (the trial records name the "
                        "targets)");
  }
  if (root["views_from"]) {
    fs::path dir = read<std::string>(root["views_from"], "views_from", source);
    if (dir.is_relative()) dir = fs::path(source).parent_path() / dir;
    s.views_from = dir.lexically_normal().string();
    s.recorded = read_recorded_views(s.views_from, source);
    s.scene_count = static_cast<int>(s.recorded.size());
  }
  s.base = load_config(data_dir + "/configs/paper.yaml");
  if (const YAML::Node& o = root["overrides"]) {
    if (!o.IsMap()) throw ConfigError(source + ": overrides must map section.key to a value");
    for (const auto& kv : o) {
      const std::string key = kv.first.as<std::string>();
      const std::string value = read<std::string>(kv.second, "overrides." + key, source);
      apply_override(&s.base, key + "=" + value);
      s.overrides.emplace_back(key, value);
    }
  }
  s.base.validate();
  const std::uint64_t last = s.first_seed + static_cast<std::uint64_t>(s.scene_count) - 1;
  if (s.recorded.empty() && s.first_seed <= 1099 && last >= 1000)
    throw ConfigError(source + ": seeds " + std::to_string(s.first_seed) + "-" +
                      std::to_string(last) +
                      " overlap the evaluation scenes 1000-1099 of the paper's tables; grasp data "
                      "must come from other seeds");
  return s;
}

GraspDataSpec load_grasp_data_spec(const std::string& path, const std::string& data_dir) {
  std::ifstream in(path);
  if (!in) throw InputError("grasp-data spec '" + path + "' cannot be read");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_grasp_data_spec(ss.str(), path, data_dir);
}

GraspDataSummary generate_grasp_data(const GraspDataSpec& spec, const ObjectCatalog& catalog,
                                     const robot::PandaModel& robot,
                                     const GraspDataOptions& options) {
  if (options.out_dir.empty()) throw InputError("grasp-data: no output directory given");
  if (options.jobs < 1) throw InputError("grasp-data: --jobs must be >= 1");
  fs::create_directories(options.out_dir + "/scenes");
  GraspDataSummary summary;
  // The manifest: the features must match those already written.
  const std::string manifest_path = options.out_dir + "/dataset.json";
  const json manifest = detail::dataset_manifest();
  if (fs::exists(manifest_path)) {
    std::ifstream in(manifest_path);
    json old;
    try {
      in >> old;
    } catch (const json::exception& e) {
      throw InputError(manifest_path + ": not valid JSON (" + e.what() + ")");
    }
    if (old.value("feature_names", json()) != manifest.at("feature_names"))
      throw InputError(manifest_path +
                       ": its feature_names differ from this build's; write to a new directory");
  } else {
    std::ofstream out(manifest_path);
    out << manifest.dump(2) << "\n";
  }
  std::string file = options.out_dir + "/" + spec.name + "-" + options.backend;
  if (options.shard.count > 1)
    file += ".shard-" + std::to_string(options.shard.index) + "-of-" +
            std::to_string(options.shard.count);
  file += ".jsonl";
  summary.output = file;
  // Resume: scenes whose block is complete are done; an incomplete last block (a torn line or a
  // block without its last line) is cut off and its scene labelled again.
  std::set<std::string> done;
  {
    const records::ResultsFile existing = records::read_results_file(file);
    std::size_t offset = 0, complete = 0;
    for (const std::string& line : existing.lines) {
      offset += line.size() + 1;
      const json j = json::parse(line);
      if (j.value("last_of_scene", false)) {
        done.insert(j.at("scene").get<std::string>());
        complete = offset;
      }
    }
    if (fs::exists(file) && complete < fs::file_size(file)) fs::resize_file(file, complete);
  }
  std::vector<int> pending;
  for (int i = 0; i < spec.scene_count; ++i) {
    if (!options.shard.contains(static_cast<std::size_t>(i))) continue;
    if (done.count(scene_name(spec, i))) {
      ++summary.scenes_skipped;
      continue;
    }
    pending.push_back(i);
  }
  if (options.limit && pending.size() > *options.limit) pending.resize(*options.limit);
  std::ofstream out(file, std::ios::app | std::ios::binary);
  if (!out) throw InputError("grasp-data: cannot append to '" + file + "'");
  const auto t0 = std::chrono::steady_clock::now();
  // Results arrive out of order with several workers; they are written in scene order so the file
  // does not depend on --jobs.
  std::map<std::size_t, SceneLabels> arrived;
  std::size_t next_write = 0, next_task = 0;
  auto write_ready = [&]() {
    while (arrived.count(next_write)) {
      const SceneLabels& scene = arrived[next_write];
      if (!scene.text.empty()) {
        out << scene.text << "\n";
        out.flush();
        summary.labels += scene.labels;
        summary.positives += scene.positives;
      }
      arrived.erase(next_write);
      ++next_write;
      ++summary.scenes_done;
      if (options.on_progress)
        options.on_progress(summary.scenes_done, pending.size(), summary.labels);
    }
  };
  auto run = [&](std::size_t task, double* wall) {
    return label_scene(spec, pending[task], catalog, robot, options, wall);
  };
  if (options.jobs == 1) {
    for (std::size_t t = 0; t < pending.size(); ++t) {
      arrived[t] = run(t, &summary.label_cpu_s);
      write_ready();
    }
  } else {
    std::map<std::size_t, std::string> failures;
    run_in_worker_processes(
        options.jobs,
        [&](std::size_t t) {
          try {
            double wall = 0.0;
            const SceneLabels scene = run(t, &wall);
            return "ok " + std::to_string(wall) + " " + std::to_string(scene.labels) + " " +
                   std::to_string(scene.positives) + "\n" + scene.text;
          } catch (const std::exception& e) {
            return std::string("error\n") + e.what();
          }
        },
        [&]() -> std::optional<std::size_t> {
          if (next_task >= pending.size()) return std::nullopt;
          return next_task++;
        },
        [&](std::size_t t, const std::string& result) {
          if (result.rfind("ok ", 0) == 0) {
            const std::size_t eol = result.find('\n');
            std::istringstream header(result.substr(3, eol - 3));
            double wall = 0.0;
            SceneLabels scene;
            header >> wall >> scene.labels >> scene.positives;
            summary.label_cpu_s += wall;
            scene.text = result.substr(eol + 1);
            arrived[t] = std::move(scene);
          } else {
            failures[t] = result.substr(result.find('\n') + 1);
            arrived[t] = SceneLabels();
          }
          write_ready();
        },
        [&](std::size_t t, const std::string& why) {
          failures[t] = why;
          arrived[t] = SceneLabels();
          write_ready();
        });
    if (!failures.empty())
      throw InputError("grasp-data: scene " + scene_name(spec, pending[failures.begin()->first]) +
                       " failed: " + failures.begin()->second + " (" +
                       std::to_string(failures.size()) + " scenes failed; rerun to retry them)");
  }
  summary.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return summary;
}

}  // namespace nbvgrasp::experiment
