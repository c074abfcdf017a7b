# Paper Table 3 (ablation): the semantic policy with alpha in {0, 0.5, 0.9, 1.0} at T = 5, and
# T in {1, 5} at alpha = 0.5, on the same 100 evaluation scenes as Table 2. sweep_mode: separate
# varies one key at a time from the base (alpha 0.5, T 5), so the (0.5, 5) trial runs once: 5
# configurations x 100 scenes = 500 trials.
#
#   nbvgrasp experiment --config benchmarks/paper_table3.yaml --out results/ --jobs 2
#   nbvgrasp report results/paper_table3*.jsonl --out results/table3
experiment: paper_table3
description: Table 3 on the first 3 evaluation scenes (seeds 1000-1002); same experiment name and keys as paper_table3.yaml, so the full run resumes from it
base_config: ../data/configs/paper.yaml
backend: ode
overrides:
  planner.alpha: 0.5
  grasp.stability_window: 5
policies: [semantic]
scenes:
  generate:
    kind: packed
    seeds: {from: 1000, to: 1002}
trial_seeds: scene
sweep_mode: separate
sweeps:
  planner.alpha: [0.0, 0.5, 0.9, 1.0]
  grasp.stability_window: [1, 5]
