#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "nbvgrasp/core/config.hpp"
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
  Config base;                ///< data/configs/paper.yaml with the spec's overrides
  std::vector<std::pair<std::string, std::string>> overrides;
};

/// Loads a grasp-data spec (YAML: name, kinds, first_seed, scenes, views {min, max}, elevation
/// {min, max}, grasps_per_scene, overrides {key: value}). ConfigError / InputError naming the file
/// and the field.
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

}  // namespace nbvgrasp::experiment
