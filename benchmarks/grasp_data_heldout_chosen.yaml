# Held-out grasps a quality model chooses (docs/GRASPING.md, "Grasps the model chooses"): per
# object of the scene, the best candidate of data/models/grasp_quality_ode_uniform.json, then seeded
# draws among its candidates scored >= tau_q = 0.7 - the grasps a trial executes, where a model is
# judged at its choices. Both models are evaluated on these same labels. Views, scenes and labels as
# in grasp_data_heldout.yaml. Seeds 5200-5299, disjoint from the training seeds and from the
# evaluation scenes 1000-1099.
name: heldout_chosen
kinds: [packed, pile]
first_seed: 5200
scenes: 100
views: {min: 1, max: 6}
elevation_deg: {min: 30, max: 90}
grasps_per_scene: 24
selection: {model: ../data/models/grasp_quality_ode_uniform.json, min_quality: 0.7}
# Candidates as when these labels were made (before tilted approaches).
overrides:
  grasp.tilted_approaches: 0
