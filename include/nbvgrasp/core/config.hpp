#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/camera.hpp"
#include "nbvgrasp/core/voxel_grid.hpp"

namespace nbvgrasp {

/// Workspace W: the axis-aligned cube that the TSDF, semantic grid and view sampling cover.
struct WorkspaceConfig {
  Eigen::Vector3d origin{0.35, -0.15, -0.05};  ///< minimum corner (m), world frame
  double size = 0.3;                           ///< side (m); paper Table 1 "TSDF size"
  Eigen::Vector3d center() const { return origin + Eigen::Vector3d::Constant(0.5 * size); }
};

struct TsdfConfig {
  int resolution = 40;             ///< voxels per side; paper Table 1
  double truncation_voxels = 4.0;  ///< truncation distance in voxels (3 cm at 7.5 mm)
  double max_depth = 2.0;          ///< depth beyond this (m) is ignored
};

struct CameraConfig {
  PinholeIntrinsics intrinsics;  ///< D435 depth stream defaults
  double near = 0.1;             ///< renderer clipping (m)
  double far = 2.0;
  std::string depth_noise = "none";  ///< none | dex | stereo
};

/// 2D detector settings; tau_p applies to whatever detector runs.
struct DetectorConfig {
  std::string name = "oracle";        ///< oracle | noisy | files
  double confidence_threshold = 0.3;  ///< tau_p, paper Table 1
  // `noisy` detector model (see docs/DETECTORS.md).
  int min_visible_pixels = 150;             ///< fewer visible target pixels: missed
  double full_confidence_pixels = 3000;     ///< visible pixels at which confidence saturates
  double confidence_noise = 0.05;           ///< std of additive confidence noise
  double false_positive_rate = 0.1;         ///< per other visible object and frame
  double false_positive_confidence = 0.25;  ///< mean confidence of false positives
  double false_positive_spread = 0.08;      ///< std of false-positive confidence
};

struct PlannerConfig {
  std::string policy = "semantic";  ///< initial | top | random | geometric-bbox | semantic
  double hemisphere_radius = 0.45;  ///< R_s (m), paper Table 1
  int num_candidates = 64;
  double min_elevation_deg = 20.0;
  double initial_azimuth_deg = 180.0;  ///< robot side
  double initial_elevation_deg = 40.0;
  double alpha = 0.5;  ///< semantic IG weight, paper Table 1
  int max_views = 15;  ///< paper Table 1
  /// At the view budget, execute the best valid grasp if there is one (active_grasp's controller;
  /// the paper's abort rate counts trials with no valid grasp before the limit). false: abort.
  bool grasp_at_budget = true;
  bool count_unobserved = false;  ///< also count unobserved voxels as gain
  int ray_stride_px = 0;          ///< pixel stride of IG rays; 0 = about one ray per voxel at R_s
  /// Policy updates ("ticks", one view each) per second of the closed loop. 1 Hz is inferred from
  /// the paper's Table 2 (8.85 views in 8.74 s at 5 cm/s); active_grasp runs 4 Hz.
  double rate_hz = 1.0;
  /// Candidates within this distance (m) of the camera at an earlier tick are no longer chosen as
  /// x_d: the rear-side gain of a pose already observed does not shrink.
  double reached_radius = 0.05;
  /// After T ticks, exploration ends when no open candidate has a gain above this (active_grasp's
  /// min_gain; 0 = only when nothing is left to see).
  double min_gain = 0.0;
  /// The current x_d is kept unless the new argmax's gain exceeds its gain by this fraction
  /// (0 = eq. 5 at every tick; a large value = re-target only once x_d is reached or excluded).
  double switch_margin = 1.0;
};

struct GraspConfig {
  std::string detector = "learned";  ///< learned | antipodal | vgn (docs/GRASPING.md)
  double quality_threshold = 0.7;    ///< tau_q, paper Table 1
  int stability_window = 5;          ///< T, paper Table 1
  double stability_radius_voxels = 2.0;
  bool stability_consecutive = true;  ///< the T supporting views must be consecutive
  /// position: the same grasp within the radius in T ticks; quality: active_grasp's rule (the best
  /// grasp's voxel holds a valid grasp in each of the last T ticks, mean quality above tau_q).
  std::string stability_rule = "position";
  /// Beyond eq. 6, a valid grasp must touch the target: a voxel within this many voxels (per
  /// axis) of one of its planned contacts carries the target's label in the semantic map
  /// (-1 = off: eq. 6 alone). B_t of a pile holds the neighbours' surfaces too, and grasps on them
  /// pass eq. 6 (docs/GRASPING.md, "Target contact").
  int target_contact_voxels = 1;
  double friction_coefficient = 0.5;  ///< friction cone used by the analytic detector
  /// The `learned` detector also approaches surfaces facing up (normal within 30 deg of +z) from
  /// this many azimuths at `tilted_approach_deg` from vertical, besides top-down and against the
  /// normal (0 = off; docs/GRASPING.md, "Candidates").
  int tilted_approaches = 4;
  double tilted_approach_deg = 30.0;
  /// Weights of the `vgn` detector (scripts/convert_vgn_weights.py output); empty = none.
  std::string vgn_model;
  /// Model of the `learned` detector (`nbvgrasp grasp-model train`); empty = the shipped
  /// <data>/models/grasp_quality_ode.json.
  std::string quality_model;
};

struct MotionConfig {
  double linear_velocity = 0.05;  ///< camera speed between views (m/s), paper Table 1
  double angular_velocity = 0.5;  ///< cap on camera rotation speed (rad/s)
  double frame_rate = 4.0;        ///< frames integrated per second during motion (Hz)
};

/// Grasp execution (DESIGN section 6).
struct ExecutionConfig {
  double pregrasp_distance = 0.05;
  double approach_velocity = 0.05;
  double grasp_force = 10.0;    ///< N
  double gripper_speed = 0.05;  ///< m/s per finger
  double lift_height = 0.10;
  double hold_time = 1.0;        ///< s
  double success_height = 0.05;  ///< target must end this far above its start
  /// Also try the grasp turned by pi about its approach when it is closer to the arm's
  /// configuration. The hand is symmetric but for the camera on its +x face, which the detectors
  /// check on the side the pose names; turning would put it where nothing was checked.
  bool try_turned_grasp = false;
};

struct PhysicsConfig {
  std::string backend = "ode";  ///< ode | simbody
  double time_step = 0.002;     ///< s
  double friction = 1.0;        ///< object-finger / object-object coefficient
  double table_friction = 0.8;
  double rolling_friction = 0.001;  ///< ODE rhoN
  double contact_erp = 0.2;
  double contact_cfm = 1e-4;
  double settle_time = 2.0;  ///< max simulated time to let a scene come to rest (s)
  /// Resting objects sleep (ODE auto-disable): an object slower than both speeds for sleep_time is
  /// left out of the solver until something awake touches it. 0 speed = never sleep.
  double sleep_speed = 0.005;         ///< m/s
  double sleep_angular_speed = 0.05;  ///< rad/s
  double sleep_time = 0.2;            ///< s
};

/// Every parameter of a trial. Defaults are the paper's Table 1 plus DESIGN.md's;
/// data/configs/paper.yaml writes them out. Keys are "section.name" (e.g. planner.alpha).
struct Config {
  WorkspaceConfig workspace;
  TsdfConfig tsdf;
  CameraConfig camera;
  DetectorConfig detector;
  PlannerConfig planner;
  GraspConfig grasp;
  MotionConfig motion;
  ExecutionConfig execution;
  PhysicsConfig physics;

  /// Grid over W at the TSDF resolution.
  GridSpec grid() const { return GridSpec(workspace.origin, workspace.size, tsdf.resolution); }

  /// Checks every range; throws ConfigError naming the key, the value and the allowed range.
  void validate() const;
};

/// Loads a YAML file. Keys not given keep their defaults. Unknown sections/keys, wrong types and
/// out-of-range values throw ConfigError naming the file and the key.
Config load_config(const std::string& path);

/// Same as load_config on YAML text; `source` names it in messages.
Config parse_config(const std::string& yaml_text, const std::string& source = "<string>");

/// Applies "section.key=value" (as a command-line --set flag does). Throws ConfigError.
void apply_override(Config* config, const std::string& assignment);

/// Writes the full configuration as YAML (every key), so a run can record its effective parameters.
std::string to_yaml(const Config& config);

/// All keys, "section.key", in the order to_yaml writes them.
std::vector<std::string> config_keys();

}  // namespace nbvgrasp
