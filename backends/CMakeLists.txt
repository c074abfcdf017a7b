# Physics engines behind sim::PhysicsBackend (src/physics), one folder each; engine headers stay inside them.
add_subdirectory(ode)
add_subdirectory(simbody)

# register_builtin_backends(): the one place that knows every engine built in.
nbvgrasp_add_module(backends
  SOURCES
    register_backends.cpp
  DEPS nbvgrasp_physics
  PRIVATE_DEPS nbvgrasp_backend_ode nbvgrasp_backend_simbody)
