# Development experiment: a handful of scenes per policy, small enough for a laptop or a loaded CI
# box. Use it to check the pipeline and to tune; never tune on the evaluation seeds of
# paper_table2.yaml / paper_table3.yaml (docs/EXPERIMENTS.md, "Seeds").
#
#   nbvgrasp experiment --config benchmarks/dev_small.yaml --out results/ --jobs 2
#   nbvgrasp report results/dev_small.jsonl --out results/report
experiment: dev_small
description: Table 2 policies on the shipped development scenes, paper parameters, ODE
base_config: ../data/configs/paper.yaml
backend: ode
policies: [initial, top, random, geometric-bbox, semantic]
scenes:
  files:
    - ../data/scenes/simple_three.json
    - ../data/scenes/occluded_soup_can.json
# Development trial seeds (detector/noise/random-policy streams). Evaluation uses the scene seed.
trial_seeds: [1, 2, 3]
