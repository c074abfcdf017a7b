# Paper Table 2 on pile scenes: the paper places objects "with random orientations"; these scenes are
# dropped piles (random orientations, settled by ODE), >= 70 % of the target's surface occluded from
# the initial view. Same policies, parameters and evaluation seeds as paper_table2.yaml.
#
#   nbvgrasp experiment --config benchmarks/paper_table2_pile.yaml --out results/ --jobs 2
#
# Scene seeds 1000-1099 are the EVALUATION seeds: do not tune anything on them.
experiment: paper_table2_pile
description: Table 2 on pile scenes - initial, top, random, geometric-bbox, semantic; 100 scenes
base_config: ../data/configs/paper.yaml
backend: ode
policies: [initial, top, random, geometric-bbox, semantic]
scenes:
  generate:
    kind: pile
    seeds: {from: 1000, to: 1099}
trial_seeds: scene
