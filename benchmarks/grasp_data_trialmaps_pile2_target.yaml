# The grasps a trial could have executed (docs/GRASPING.md, "Labels on the maps trials see"): on
# each trial map of benchmarks/trials_train_pile2.yaml (training pile seeds 3100-3299), only candidates meant for the
# trial's target (the object nearest to both contacts), the best-scored by
# data/models/grasp_quality_ode_19k.json (sha256 80af5a41..., the model that ran the trials) first,
# then seeded draws among those >= tau_q = 0.7, then among the rest: also the target grasps the
# model rejects, which the trial never tried.
#
#   nbvgrasp experiment --config benchmarks/trials_train_pile2.yaml --out trials/trials_train_pile2 --jobs 2
#   nbvgrasp grasp-data generate --spec benchmarks/grasp_data_trialmaps_pile2_target.yaml --out gd/trialmaps_pile2_target --jobs 2
name: trialmaps_pile2_target
views_from: ../trials/trials_train_pile2
target_only: true
grasps_per_scene: 24
selection: {model: ../data/models/grasp_quality_ode_19k.json, min_quality: 0.7}
# Candidates as when these labels were made (before tilted approaches).
overrides:
  grasp.tilted_approaches: 0
