# Training data of the learned grasp quality (docs/GRASPING.md, "Grasp data"). Seeds 2000-2199:
# development seeds, disjoint from the evaluation scenes 1000-1099 of the paper's tables.
name: train
kinds: [packed, pile]
first_seed: 2000
scenes: 200
views: {min: 1, max: 6}
elevation_deg: {min: 30, max: 90}
grasps_per_scene: 24
# Candidates as when these labels were made (before tilted approaches).
overrides:
  grasp.tilted_approaches: 0
