# The engine-agnostic physics: the PhysicsBackend interface and its registry, the grasp executor and
# the scene generator (settling on an engine, occlusion from eval; only with NBVGRASP_WITH_EVAL).
# The engines themselves live in backends/ and depend on this library only.
set(NBVGRASP_PHYSICS_SOURCES grasp_executor.cpp physics_backend.cpp)
if(NBVGRASP_WITH_EVAL)
  list(APPEND NBVGRASP_PHYSICS_SOURCES scene_generator.cpp)
endif()
nbvgrasp_add_module(physics
  SOURCES ${NBVGRASP_PHYSICS_SOURCES}
  DEPS nbvgrasp_sim nbvgrasp_robot nbvgrasp_records)
if(NBVGRASP_WITH_EVAL)
  target_link_libraries(nbvgrasp_physics PRIVATE nbvgrasp_eval)
endif()
