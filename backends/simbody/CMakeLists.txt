# Simbody 3.7 (Debian libsimbody-dev): the only module that includes <Simbody.h>. The CMake package, not
# simbody.pc (which injects -std=c++11); its headers come in as SYSTEM includes.
nbvgrasp_add_module(backend_simbody
  SOURCES
    flat_half_space_mesh_tracker.cpp
    foundation_contact_force.cpp
    local_mesh_mesh_tracker.cpp
    simbody_backend.cpp
    simbody_meshes.cpp
  DEPS nbvgrasp_physics
  PRIVATE_DEPS ${Simbody_LIBRARIES})
target_include_directories(nbvgrasp_backend_simbody SYSTEM PRIVATE ${Simbody_INCLUDE_DIR})
