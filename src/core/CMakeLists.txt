nbvgrasp_add_module(core
  SOURCES
    aabb.cpp
    camera.cpp
    config.cpp
    geometry.cpp
    mesh_io.cpp
    npy.cpp
    object_catalog.cpp
    rng.cpp
    triangle_mesh.cpp
    voxel_grid.cpp
  DEPS Eigen3::Eigen Threads::Threads
  PRIVATE_DEPS ${NBVGRASP_YAML_TARGET} nlohmann_json::nlohmann_json)
target_compile_definitions(nbvgrasp_core PRIVATE NBVGRASP_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
