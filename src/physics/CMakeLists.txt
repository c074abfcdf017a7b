# The engine-agnostic physics: the PhysicsBackend interface and its registry, the grasp executor and
# the scene generator (settling on an engine, occlusion from eval). The engines themselves live in
# backends/ and depend on this library only.
nbvgrasp_add_module(physics
  SOURCES
    grasp_executor.cpp
    physics_backend.cpp
    scene_generator.cpp
  DEPS nbvgrasp_sim nbvgrasp_robot nbvgrasp_records
  PRIVATE_DEPS nbvgrasp_eval)
