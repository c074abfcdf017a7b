# Training data of the learned grasp quality (docs/GRASPING.md, "Grasps the model chooses"): the
# grasps a trial would execute. Per object of the scene, the best candidate of the model trained on
# the uniform draws of train, train2 and train3 (data/models/grasp_quality_ode_uniform.json), then
# seeded draws among its candidates scored >= tau_q = 0.7; same views, scenes and labels as the
# uniform specs. Seeds 2600-2799: development seeds, disjoint from the evaluation scenes 1000-1099.
name: train4
kinds: [packed, pile]
first_seed: 2600
scenes: 200
views: {min: 1, max: 6}
elevation_deg: {min: 30, max: 90}
grasps_per_scene: 24
selection: {model: ../data/models/grasp_quality_ode_uniform.json, min_quality: 0.7}
