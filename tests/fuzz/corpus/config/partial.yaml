planner:
  policy: semantic
  alpha: 0.5
  count_unobserved: true
tsdf: {resolution: 40}
workspace:
  origin: [0.35, -0.15, -0.05]
camera:
  depth_noise: dex
