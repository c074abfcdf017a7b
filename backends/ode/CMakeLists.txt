# ODE 0.16 (Debian libode-dev, double precision, OPCODE collider): the only module that includes <ode/ode.h>.
nbvgrasp_add_module(backend_ode
  SOURCES
    ode_backend.cpp
    pad_contacts.cpp
    table_contacts.cpp
  DEPS nbvgrasp_physics
  PRIVATE_DEPS PkgConfig::ODE)
