# Paper Table 3 on the remaining 60 evaluation scenes (seeds 1040-1099): the same experiment name and
# keys as paper_table3.yaml, so the full 100-scene run resumes from these records.
#
#   nbvgrasp experiment --config benchmarks/paper_table3_60.yaml --out results/ --jobs 2
#   nbvgrasp report results/paper_table3.jsonl --out results/table3
experiment: paper_table3
description: Table 3 - semantic IG weight alpha and stability window T (scenes 1040-1099)
base_config: ../data/configs/paper.yaml
backend: ode
overrides:
  planner.alpha: 0.5
  grasp.stability_window: 5
policies: [semantic]
scenes:
  generate:
    kind: packed
    seeds: {from: 1040, to: 1099}
trial_seeds: scene
sweep_mode: separate
sweeps:
  planner.alpha: [0.0, 0.5, 0.9, 1.0]
  grasp.stability_window: [1, 5]
