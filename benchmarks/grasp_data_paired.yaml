# Extra packed scenes for the paired ODE/Simbody labels (docs/ENGINES.md): seeds 5100-5139, used for
# no fitting decision. Run the same spec on both engines; lines pair by (scene, candidate).
#
#   nbvgrasp grasp-data generate --spec benchmarks/grasp_data_paired.yaml --out gd/paired --jobs 2
#   nbvgrasp grasp-data generate --spec benchmarks/grasp_data_paired.yaml --out gd/paired --jobs 2 \
#       --backend simbody
name: paired
kinds: [packed]
first_seed: 5100
scenes: 40
views: {min: 1, max: 6}
elevation_deg: {min: 30, max: 90}
grasps_per_scene: 24
# Candidates as when these labels were made (before tilted approaches).
overrides:
  grasp.tilted_approaches: 0
