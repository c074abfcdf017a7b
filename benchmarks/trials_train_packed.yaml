# Semantic-policy trials whose views feed grasp data on the maps trials see (training seeds 3000-3099;
# docs/GRASPING.md, "Labels on the maps trials see"). The records' views, not their outcomes, are
# used: `grasp-data generate` with `views_from` labels grasps on each trial's final map.
#
#   nbvgrasp experiment --config benchmarks/trials_train_packed.yaml --out trials/trials_train_packed --jobs 2
experiment: trials_train_packed
description: semantic trials on packed scenes 3000-3099 (views for grasp data)
base_config: ../data/configs/paper.yaml
backend: ode
# The model that ran these trials (the shipped one until 2026-12-25); run from the repository root.
overrides:
  grasp.quality_model: data/models/grasp_quality_ode_19k.json
  grasp.tilted_approaches: 0   # the detector these trials ran with (before tilted approaches)
policies: [semantic]
scenes:
  generate:
    kind: packed
    seeds: {from: 3000, to: 3099}
trial_seeds: scene
