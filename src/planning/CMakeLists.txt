nbvgrasp_add_module(planning
  SOURCES
    information_gain.cpp
    ray_arena.cpp
    policy.cpp
    view_sampler.cpp
    voxel_ray_caster.cpp
  DEPS nbvgrasp_perception)
