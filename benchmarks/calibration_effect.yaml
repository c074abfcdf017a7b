# Effect of the camera extrinsic on grasping (docs/CALIBRATION.md): the semantic policy on the
# shipped scenes; run three times, each into its own --out, with the extrinsic the planner believes:
#   nbvgrasp experiment --config benchmarks/calibration_effect.yaml --out results/calib_true
#   nbvgrasp experiment --config benchmarks/calibration_effect.yaml --out results/calib_perturbed \
#       --camera-calibration data/calibration/perturbed_5mm_2deg.calib.yaml
#   nbvgrasp experiment --config benchmarks/calibration_effect.yaml --out results/calib_recalibrated \
#       --camera-calibration data/calibration/recalibrated.calib.yaml
# The simulated camera always sits at the true mount of data/robots/panda.yaml.
experiment: calibration_effect
description: semantic policy, shipped scenes, seeds 1-2; true / perturbed / recalibrated extrinsic
base_config: ../data/configs/paper.yaml
backend: ode
policies: [semantic]
scenes:
  files:
    - ../data/scenes/simple_three.json
    - ../data/scenes/occluded_soup_can.json
trial_seeds: [1, 2]
