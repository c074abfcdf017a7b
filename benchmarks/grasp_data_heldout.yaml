# Held-out scenes of the learned grasp quality (metrics in docs/GRASPING.md): seeds 5000-5099, used
# for no fitting decision.
name: heldout
kinds: [packed, pile]
first_seed: 5000
scenes: 100
views: {min: 1, max: 6}
elevation_deg: {min: 30, max: 90}
grasps_per_scene: 24
# Candidates as when these labels were made (before tilted approaches).
overrides:
  grasp.tilted_approaches: 0
