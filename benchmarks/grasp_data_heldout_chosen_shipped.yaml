# Held-out grasps the 19,200-label quality model chooses (docs/GRASPING.md, "Grasps the model
# chooses"): as grasp_data_heldout_chosen.yaml (seeds 5200-5299, same scenes and views), but chosen
# by data/models/grasp_quality_ode_19k.json (the shipped model of 2026-12-24) - how often the grasps
# it would execute hold, and how well its q predicts that.
name: heldout_chosen_shipped
kinds: [packed, pile]
first_seed: 5200
scenes: 100
views: {min: 1, max: 6}
elevation_deg: {min: 30, max: 90}
grasps_per_scene: 24
selection: {model: ../data/models/grasp_quality_ode_19k.json, min_quality: 0.7}
# Candidates as when these labels were made (before tilted approaches).
overrides:
  grasp.tilted_approaches: 0
