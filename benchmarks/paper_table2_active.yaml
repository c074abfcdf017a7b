# Paper Table 2 (Kweon & Jeon, "Semantic-Aware Active Perception for Next-Best-View Grasp Planning"):
# five policies on 100 heavily occluded scenes (>= 70 % of the target's surface occluded from the
# initial view), ODE, the paper's parameters (data/configs/paper.yaml = Table 1).
#
#   nbvgrasp experiment --config benchmarks/paper_table2.yaml --out results/ --jobs 2
#   nbvgrasp report results/paper_table2*.jsonl --out results/table2
#
# On a cluster: deploy/README.md (one shard per Slurm array task / Kubernetes Job index).
# Scene seeds 1000-1099 are the EVALUATION seeds: do not tune anything on them. Development seeds
# are 1-99 (benchmarks/dev_small.yaml and your own specs).
experiment: paper_table2
description: Table 2 active policies (semantic, geometric-bbox) on the first 10 evaluation scenes; same keys as paper_table2.yaml
base_config: ../data/configs/paper.yaml
backend: ode
policies: [semantic, geometric-bbox]
scenes:
  generate:
    kind: packed
    seeds: {from: 1000, to: 1009}
trial_seeds: scene
