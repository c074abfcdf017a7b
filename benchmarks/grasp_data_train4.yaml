# Grasps the quality model chooses (docs/GRASPING.md, "Grasps the model chooses"), as training
# data: per object of the scene, the best candidate of data/models/grasp_quality_ode_uniform.json
# (sha256 4784c397..., trained on the uniform draws of train, train2 and train3; the shipped model
# until 2026-12-24), then seeded draws among its candidates scored >= tau_q = 0.7; views, scenes
# and labels as in the uniform specs. Seeds 2600-2799: development seeds, disjoint from the
# evaluation scenes 1000-1099. The shipped model is trained on train-train4 (data/models/README.md).
name: train4
kinds: [packed, pile]
first_seed: 2600
scenes: 200
views: {min: 1, max: 6}
elevation_deg: {min: 30, max: 90}
grasps_per_scene: 24
selection: {model: ../data/models/grasp_quality_ode_uniform.json, min_quality: 0.7}
# Candidates as when these labels were made (before tilted approaches).
overrides:
  grasp.tilted_approaches: 0
