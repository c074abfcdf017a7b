# nbvgrasp configuration: the parameters of Kweon & Jeon, "Semantic-Aware Active Perception for
# Next-Best-View Grasp Planning", Table 1, plus the defaults of DESIGN.md. Every key is listed;
# `nbvgrasp ... --set section.key=value` overrides one.

workspace:
  origin: [0.35, -0.15, -0.05]  # minimum corner of W (m); table top at z = 0
  size: 0.3                     # Table 1: TSDF size (0.3 m)^3

tsdf:
  resolution: 40                # Table 1: voxel count per side
  truncation_voxels: 4.0        # 3 cm at 7.5 mm voxels
  max_depth: 2.0                # depth beyond this is ignored (m)

camera:                         # RealSense D435 depth stream, 640 x 480
  width: 640
  height: 480
  fx: 384.2
  fy: 384.2
  cx: 319.5
  cy: 236.4
  near: 0.1
  far: 2.0
  depth_noise: none             # none (paper) | dex (VGN) | stereo

detector:
  name: oracle                  # oracle (paper's simulation) | noisy | files
  confidence_threshold: 0.3     # Table 1: tau_p
  min_visible_pixels: 150       # noisy: fewer visible target pixels -> missed
  full_confidence_pixels: 3000.0
  confidence_noise: 0.05
  false_positive_rate: 0.1
  false_positive_confidence: 0.25
  false_positive_spread: 0.08

planner:
  policy: semantic              # initial | top | random | geometric-bbox | semantic
  hemisphere_radius: 0.45       # Table 1: R_s (m)
  num_candidates: 64
  min_elevation_deg: 20.0
  initial_azimuth_deg: 180.0
  initial_elevation_deg: 40.0
  alpha: 0.5                    # Table 1: semantic IG weight
  max_views: 15                 # Table 1
  grasp_at_budget: true         # at the budget, execute the best valid grasp (active_grasp); false: abort
  count_unobserved: false
  ray_stride_px: 0              # 0 = about one ray per voxel at R_s
  rate_hz: 1.0                  # policy updates (views) per second; inferred from Table 2 (active_grasp: 4)
  reached_radius: 0.05          # candidates this close (m) to an earlier tick's camera are not chosen again
  min_gain: 0.0                 # after T ticks, stop exploring when no candidate's gain exceeds this
  switch_margin: 1.0            # keep x_d unless the new argmax doubles its gain (0 = eq. 5 at every tick)

grasp:
  detector: learned             # learned (q = P(success), data/models) | antipodal (hand-set q) | vgn
  quality_threshold: 0.7        # Table 1: tau_q
  stability_window: 5           # Table 1: T
  stability_radius_voxels: 2.0
  stability_consecutive: true
  stability_rule: position      # position | quality (active_grasp's rule)
  target_contact_voxels: 1      # a valid grasp touches a target-labelled voxel (-1 = eq. 6 alone)
  friction_coefficient: 0.5
  tilted_approaches: 4          # learned detector: tilted approaches to surfaces facing up (0 = off)
  tilted_approach_deg: 30.0     # their angle from vertical
  vgn_model: ""                 # weights of the vgn detector (docs/GRASPING.md); empty = none
  quality_model: ""             # model of the learned detector; empty = data/models/grasp_quality_ode.json

motion:
  linear_velocity: 0.05         # Table 1: 5 cm/s
  angular_velocity: 0.5
  frame_rate: 4.0               # frames fused per second while moving (ticks fuse theirs too)

execution:
  pregrasp_distance: 0.05
  approach_velocity: 0.05
  grasp_force: 10.0
  gripper_speed: 0.05
  lift_height: 0.1
  hold_time: 1.0
  success_height: 0.05
  try_turned_grasp: false       # execute the pose as given: the detector checked its camera side

physics:
  backend: ode                  # ode | simbody
  time_step: 0.002              # s (docs/PHYSICS.md)
  friction: 1.0
  table_friction: 0.8
  rolling_friction: 0.001
  contact_erp: 0.2
  contact_cfm: 0.0001
  settle_time: 2.0
  sleep_speed: 0.005            # resting objects sleep (ODE auto-disable) below this speed (m/s; 0 = never)
  sleep_angular_speed: 0.05     # ... and this angular speed (rad/s)
  sleep_time: 0.2               # ... for this long (s)
