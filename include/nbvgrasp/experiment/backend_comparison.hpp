#pragma once

// Cross-engine comparison of grasp outcomes (`nbvgrasp compare-backends`, docs/ENGINES.md): the
// same settled scene, saved once and loaded by every engine, the same grasps planned on it from a
// fixed set of views, each executed by GraspExecutor on every engine from an identical initial
// state.

#include <array>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/grasp/grasp.hpp"
#include "nbvgrasp/physics/grasp_executor.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp {
class ObjectCatalog;
namespace robot {
class PandaModel;
}
}  // namespace nbvgrasp

namespace nbvgrasp::sim {

/// One engine's execution of one grasp.
struct EngineRun {
  std::string backend;
  GraspOutcome outcome;
  /// Largest displacement of any object (target included) while the scene settled in this engine
  /// before the execution (m): how far the engine's rest state is from the saved one.
  double settle_displacement = 0.0;
  double wall_time = 0.0;  ///< s of the execution (not deterministic)
};

/// One planned grasp executed on every engine.
struct GraspComparison {
  int scene_index = 0;
  std::string scene;  ///< scene name
  std::string scene_file;
  int grasp_index = 0;  ///< rank among the scene's planned grasps (0 = best)
  int target_index = -1;
  grasp::Grasp grasp;
  std::vector<EngineRun> runs;  ///< in the order of ComparisonOptions::backends
};

/// count / mean / median / max of a sample (all 0 when empty).
struct SampleStats {
  int count = 0;
  double mean = 0.0;
  double median = 0.0;
  double max = 0.0;
};
SampleStats sample_stats(std::vector<double> values);

/// Cohen's kappa of two raters' binary (success / failure) judgements from the 2 x 2 counts. When
/// chance agreement is 1 (both raters constant and equal) kappa is undefined: returns NaN.
double cohens_kappa(int both_success, int both_fail, int first_only, int second_only);

/// Aggregate over the comparisons of exactly two engines.
struct ComparisonSummary {
  std::array<std::string, 2> backends;
  int grasps = 0;
  int both_success = 0;
  int both_fail = 0;
  int first_only = 0;               ///< only backends[0] succeeded
  int second_only = 0;              ///< only backends[1] succeeded
  double observed_agreement = 0.0;  ///< p_o
  double chance_agreement = 0.0;    ///< p_e
  double kappa = 0.0;               ///< NaN when undefined
  int same_type = 0;                ///< grasps whose outcome type is the same on both engines
  /// Per engine: count of every GraspOutcomeType name (all types present, zeros included).
  std::array<std::map<std::string, int>, 2> outcome_counts;
  /// confusion[type on backends[0]][type on backends[1]] (only non-zero cells).
  std::map<std::string, std::map<std::string, int>> confusion;
  std::array<SampleStats, 2> slip;                 ///< GraspEvidence::slip of successful grasps (m)
  std::array<SampleStats, 2> other_displacement;   ///< GraspEvidence::max_other_displacement (m)
  std::array<SampleStats, 2> target_lift;          ///< GraspEvidence::target_lift (m)
  std::array<SampleStats, 2> settle_displacement;  ///< EngineRun::settle_displacement (m)
  std::array<SampleStats, 2> wall_time;            ///< s per grasp execution
};

/// Summarises comparisons whose runs hold exactly two engines, in the same order everywhere; throws
/// InputError otherwise.
ComparisonSummary summarize_comparisons(const std::vector<GraspComparison>& comparisons);

/// One JSON object (a single line) per comparison: scene, grasp, and per engine the outcome JSON of
/// grasp_outcome_to_json plus settle displacement and wall time.
std::string comparison_to_json(const GraspComparison& comparison);
/// The summary as one JSON object (kappa null when undefined).
std::string summary_to_json(const ComparisonSummary& summary);
/// The summary as Markdown tables: agreement matrix with kappa, outcome types per engine, the type
/// confusion, displacement / slip / lift statistics and wall time per grasp.
std::string summary_to_markdown(const ComparisonSummary& summary);

/// The fixed views grasps are planned from: `count` cameras on the view hemisphere (radius
/// planner.sphere_radius around the workspace centre) at elevation 50 deg, evenly spaced in azimuth
/// starting from the robot side (180 deg).
std::vector<Pose> planning_views(const Config& config, int count = 4);

/// Plans grasps on the scene's target: renders depth from each view (ground-truth scene, the
/// configured depth noise off), fuses it into a TSDF, runs the configured grasp detector and keeps
/// the candidates that pass GraspFilter inside the target's ground-truth box, best first, at most
/// `max_grasps`. Throws InputError when the scene has no target.
std::vector<grasp::Grasp> plan_target_grasps(const Scene& scene, const ObjectCatalog& catalog,
                                             const Config& config, const std::vector<Pose>& views,
                                             int max_grasps);

/// Options of one comparison grasp.
struct CompareOptions {
  std::vector<std::string> backends{"ode", "simbody"};
  double settle_time =
      0.2;  ///< s each engine lets the loaded scene settle (arm held) before executing
  GraspExecutorOptions executor;
};

/// Executes `g` on each backend, each built fresh from `scene` with the arm at the ready
/// configuration and the gripper open (identical initial states). Unknown backends throw
/// NotFoundError; engine blow-ups are outcomes (kPhysicsError).
GraspComparison compare_grasp(const Scene& scene, const ObjectCatalog& catalog,
                              const robot::PandaModel& robot, const Config& config,
                              const grasp::Grasp& g, const CompareOptions& options);

}  // namespace nbvgrasp::sim
