#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/rng.hpp"
#include "nbvgrasp/experiment/experiment.hpp"
#include "nbvgrasp/grasp/grasp.hpp"
#include "nbvgrasp/physics/grasp_executor.hpp"

namespace nbvgrasp {
class ObjectCatalog;
namespace robot {
class PandaModel;
}
}  // namespace nbvgrasp

namespace nbvgrasp::experiment {

/// A scene whose map is fused from the views a trial took (GraspDataSpec::views_from).
struct RecordedViews {
  std::string scene;  ///< the trial's scene name ("pile-2800"); its file is <views_from>/scenes/
  std::uint64_t seed = 0;
  std::string kind;         ///< the scene name's prefix ("pile")
  std::string target;       ///< the trial's target object id
  std::vector<Pose> views;  ///< the camera poses the trial fused (camera_true), in order
};

/// What `nbvgrasp grasp-data generate` labels (docs/GRASPING.md, "Grasp data"): VGN's
/// self-supervised protocol on our own scenes, maps and engines.
struct GraspDataSpec {
  std::string name = "grasp_data";                   ///< output <out>/<name>-<engine>.jsonl
  std::string source;                                ///< the spec file (messages)
  std::vector<std::string> kinds{"packed", "pile"};  ///< scene i uses kinds[i % size]
  std::uint64_t first_seed = 2000;                   ///< scene i has seed first_seed + i
  int scene_count = 10;
  int min_views = 1;  ///< views fused per scene, drawn uniformly in [min, max]
  int max_views = 6;
  double min_elevation_deg = 30.0;  ///< random views on the hemisphere of radius R_s
  double max_elevation_deg = 90.0;
  int grasps_per_scene = 40;  ///< candidates executed per scene (half among the analytic detector's
                              ///< accepted ones when it has any)
  /// Empty: the draw above (VGN's protocol). Otherwise a quality model file whose choices are
  /// labelled, as a trial makes them: per object (the one nearest to both contacts), its
  /// best-scored candidate, then seeded draws among its candidates scored >= selection_min_quality,
  /// the objects taken in turn; uniform draws fill up when too few reach it. Trials execute the
  /// argmax of q over one object's grasps, where a model trained on uniform draws is
  /// over-confident (docs/GRASPING.md, "Grasps the model chooses").
  std::string selection_model;
  double selection_min_quality = 0.7;
  /// Empty: generated scenes and random views. Otherwise an experiment's output folder (its
  /// scenes/ and *.jsonl trial records): scene i is the i-th record's scene, fused from the views
  /// that trial took, so the labels come from the maps trials see (occluded targets, the policy's
  /// views). kinds, first_seed, scenes, views and elevation_deg do not apply.
  std::string views_from;
  std::vector<RecordedViews> recorded;  ///< read from views_from when the spec is loaded
  /// With views_from: draw only among the candidates meant for the trial's target (the object
  /// nearest to both contacts is the target): what the trial could have executed.
  bool target_only = false;
  Config base;  ///< data/configs/paper.yaml with the spec's overrides
  std::vector<std::pair<std::string, std::string>> overrides;
};

/// Loads a grasp-data spec (YAML: name, kinds, first_seed, scenes, views {min, max}, elevation
/// {min, max}, grasps_per_scene, selection {model, min_quality}, overrides {key: value}; the
/// selection model's path is relative to the spec's folder). ConfigError / InputError naming the
/// file and the field.
GraspDataSpec load_grasp_data_spec(const std::string& path, const std::string& data_dir);
GraspDataSpec parse_grasp_data_spec(const std::string& yaml_text, const std::string& source,
                                    const std::string& data_dir);

struct GraspDataOptions {
  std::string out_dir;
  std::string backend = "ode";  ///< engine that executes (and labels) the grasps
  int jobs = 1;                 ///< worker processes, each labelling whole scenes
  Shard shard;
  std::optional<std::size_t> limit;  ///< label at most this many pending scenes
  std::function<void(std::size_t done, std::size_t total, std::size_t labels)> on_progress;
};

struct GraspDataSummary {
  std::string output;
  std::size_t scenes_done = 0;     ///< labelled in this run
  std::size_t scenes_skipped = 0;  ///< already in the output
  std::size_t labels = 0;          ///< written in this run
  std::size_t positives = 0;
  double wall_s = 0.0;
  double label_cpu_s = 0.0;  ///< summed wall time of the executions in the workers
};

/// The grasps GraspDataSpec::selection_model labels, as indices into q: q[i] is candidate i's
/// score, object_of[i] the object it is meant for (read only where q[i] >= min_quality). Round 1
/// takes each object's best-scored candidate (objects in index order, ties to the lower index);
/// later rounds a draw from `rng` among each object's remaining ones scored >= min_quality; draws
/// among those scored lower fill up to `want`. Fewer when there are fewer candidates. InputError
/// when the sizes differ or an object index is out of range.
std::vector<std::size_t> choose_grasps_per_object(const std::vector<double>& q,
                                                  const std::vector<int>& object_of,
                                                  double min_quality, std::size_t object_count,
                                                  std::size_t want, Rng* rng);

/// One label: `grasp` executed on a fresh engine built from `scene`, starting at the pregrasp
/// (GraspExecutorOptions::start_at_pregrasp: contact there is a collision), closing with
/// config.execution's force, lifting and holding; success = object `object_index` held at the end.
/// Engine blow-ups are kPhysicsError outcomes.
sim::GraspOutcome execute_grasp_from_pregrasp(const sim::Scene& scene, const ObjectCatalog& catalog,
                                              const robot::PandaModel& robot, const Config& config,
                                              const std::string& backend_name,
                                              const grasp::Grasp& grasp, int object_index);

/// Labels the spec's scenes (of `options.shard`, not yet in the output): generates each scene
/// (SceneGenerator, ODE settling, cached as <out>/scenes/<scene>.json so another engine labels the
/// same scene), fuses 1-6 random rendered views into the TSDF, takes the learned detector's
/// candidates (certain rejections only), draws grasps_per_scene of them (seeded) and executes each
/// with a fresh engine from the pregrasp (GraspExecutorOptions::start_at_pregrasp): label 1 when
/// the object the contacts lie on is held after the lift and hold. Writes <out>/dataset.json
/// (format, version, feature names, spec) and one JSON line per grasp. Resumable: a scene's lines
/// are written together; scenes already in the output are skipped, a torn last line is removed.
/// Same spec and engine give the same bytes (any --jobs, after any resume).
GraspDataSummary generate_grasp_data(const GraspDataSpec& spec, const ObjectCatalog& catalog,
                                     const robot::PandaModel& robot,
                                     const GraspDataOptions& options);

struct GraspFeaturizeSummary {
  std::vector<std::string> outputs;  ///< label files written
  std::size_t scenes = 0;            ///< scene blocks recomputed
  std::size_t labels = 0;
  double wall_s = 0.0;
};

/// Recomputes the features of every label of the dataset in `in_dir` (dataset.json, scenes/,
/// *.jsonl, as generate_grasp_data writes them) with this build's feature list, without executing
/// any grasp: each scene's map is fused again from its scene file and the stored views (spec.base
/// gives the map's settings), its candidates found again and each label's candidate taken by
/// index. Writes `out_dir` (a new directory) with the same lines, scenes and manifest but this
/// build's features: what generate_grasp_data of this build writes for the same spec. InputError
/// naming the file and line when a candidate's pose or width, or a feature that both builds
/// compute, differs from the stored one (the data came from another map or sampler), when a file
/// is missing, torn or not JSON, or out_dir already holds a dataset.
GraspFeaturizeSummary featurize_grasp_data(const GraspDataSpec& spec, const ObjectCatalog& catalog,
                                           const std::string& in_dir, const std::string& out_dir);

}  // namespace nbvgrasp::experiment
