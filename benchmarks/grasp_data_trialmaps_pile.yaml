# Labels on the maps trials see (docs/GRASPING.md, "Labels on the maps trials see"): each scene is
# a semantic-policy trial of benchmarks/trials_train_pile.yaml (training pile seeds 2800-2999, >= 70 % of the
# target occluded at the start), fused from the views that trial took (its record's camera_true
# poses). Per object the grasps data/models/grasp_quality_ode_19k.json (sha256 80af5a41..., the
# model that ran the trials) chooses, then seeded draws among its candidates >= tau_q = 0.7,
# uniform draws filling up.
#
#   nbvgrasp experiment --config benchmarks/trials_train_pile.yaml --out trials/trials_train_pile --jobs 2
#   nbvgrasp grasp-data generate --spec benchmarks/grasp_data_trialmaps_pile.yaml --out gd/trialmaps_pile --jobs 2
name: trialmaps_pile
views_from: ../trials/trials_train_pile
grasps_per_scene: 24
selection: {model: ../data/models/grasp_quality_ode_19k.json, min_quality: 0.7}
# Candidates as when these labels were made (before tilted approaches).
overrides:
  grasp.tilted_approaches: 0
