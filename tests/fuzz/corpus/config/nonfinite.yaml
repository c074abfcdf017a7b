tsdf:
  resolution: .nan
camera:
  fx: .inf
