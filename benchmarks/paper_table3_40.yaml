# Paper Table 3 on the first 40 evaluation scenes (seeds 1000-1039): the same experiment name and
# keys as paper_table3.yaml, so the full 100-scene run resumes from these records.
#
#   nbvgrasp experiment --config benchmarks/paper_table3_40.yaml --out results/ --jobs 2
#   nbvgrasp report results/paper_table3.jsonl --out results/table3
experiment: paper_table3
description: Table 3 - semantic IG weight alpha and stability window T (first 40 scenes)
base_config: ../data/configs/paper.yaml
backend: ode
overrides:
  planner.alpha: 0.5
  grasp.stability_window: 5
policies: [semantic]
scenes:
  generate:
    kind: packed
    seeds: {from: 1000, to: 1039}
trial_seeds: scene
sweep_mode: separate
sweeps:
  planner.alpha: [0.0, 0.5, 0.9, 1.0]
  grasp.stability_window: [1, 5]
