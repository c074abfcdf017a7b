# Effect of the camera extrinsic on grasping over generated clutter (docs/CALIBRATION.md): the
# semantic policy on 12 packed scenes of development seeds 3000-3011 (not the evaluation seeds of
# Tables 2 and 3); run three times, each into its own --out, with the extrinsic the planner believes:
#   nbvgrasp experiment --config benchmarks/calibration_effect_generated.yaml --out results/calibgen_true
#   nbvgrasp experiment --config benchmarks/calibration_effect_generated.yaml --out results/calibgen_perturbed \
#       --camera-calibration data/calibration/perturbed_5mm_2deg.calib.yaml
#   nbvgrasp experiment --config benchmarks/calibration_effect_generated.yaml --out results/calibgen_recalibrated \
#       --camera-calibration data/calibration/recalibrated.calib.yaml
# The three runs generate the same scenes (same seeds). The simulated camera always sits at the true
# mount of data/robots/panda.yaml.
experiment: calibration_effect_generated
description: semantic policy, 12 generated packed scenes (seeds 3000-3011); true / perturbed / recalibrated extrinsic
base_config: ../data/configs/paper.yaml
backend: ode
policies: [semantic]
scenes:
  generate:
    kind: packed
    seeds: {from: 3000, to: 3011}
trial_seeds: scene
