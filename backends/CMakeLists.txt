# Physics engines behind sim::PhysicsBackend (src/physics), one folder each; engine headers stay inside them.
add_subdirectory(ode)
if(NBVGRASP_WITH_SIMBODY)
  add_subdirectory(simbody)
endif()

# register_builtin_backends(): the one place that knows every engine built in.
nbvgrasp_add_module(backends
  SOURCES
    register_backends.cpp
  DEPS nbvgrasp_physics
  PRIVATE_DEPS nbvgrasp_backend_ode)
if(NBVGRASP_WITH_SIMBODY)
  target_link_libraries(nbvgrasp_backends PRIVATE nbvgrasp_backend_simbody)
  target_compile_definitions(nbvgrasp_backends PRIVATE NBVGRASP_HAVE_SIMBODY=1)
endif()
