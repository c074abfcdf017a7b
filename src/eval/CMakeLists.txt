# CGAL stays inside these .cpp files (its compile cost per translation unit: docs/PERFORMANCE.md).
nbvgrasp_add_module(eval
  SOURCES
    mesh_preparation.cpp
    ground_truth.cpp
    visibility.cpp
    reconstruction_metrics.cpp
  DEPS nbvgrasp_core nbvgrasp_perception
  PRIVATE_DEPS CGAL::CGAL nlohmann_json::nlohmann_json TBB::tbb)
