#pragma once

// Shared fixtures of the physics tests: a catalog with analytic boxes next to the YCB objects, and
// scenes built from them.

#include <string>

#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/sim/scene.hpp"
#include "test_shapes.hpp"

namespace nbvgrasp::test {

inline std::string data_dir() { return NBVGRASP_TEST_DATA_DIR; }

/// Adds a solid box of uniform density with full sides `size` to the catalog (render = collision
/// mesh).
inline void add_box(ObjectCatalog* catalog, const std::string& id, const Eigen::Vector3d& size,
                    double mass) {
  ObjectInfo info;
  info.id = id;
  info.class_name = id;
  info.mass = mass;
  info.inertia = Eigen::Vector3d(mass / 12.0 * (size.y() * size.y() + size.z() * size.z()),
                                 mass / 12.0 * (size.x() * size.x() + size.z() * size.z()),
                                 mass / 12.0 * (size.x() * size.x() + size.y() * size.y()))
                     .asDiagonal();
  info.bbox_min = -0.5 * size;
  info.bbox_max = 0.5 * size;
  info.volume = size.prod();
  info.graspable = size.minCoeff() < 0.075;
  info.render_mesh = id + ".render.ply";
  info.collision_mesh = id + ".collision.ply";
  catalog->add(info);
  catalog->set_meshes(id, make_box(size), make_box(size));
}

/// The real YCB catalog plus "box5" (a 5 cm cube of 0.3 kg: 2400 kg/m^3, heavy enough that a 1 N
/// grip cannot hold it with mu = 1) and "box5_light" (the same cube at 0.1 kg).
inline ObjectCatalog physics_catalog() {
  ObjectCatalog catalog = ObjectCatalog::load(data_dir() + "/objects/catalog.json");
  add_box(&catalog, "box5", Eigen::Vector3d::Constant(0.05), 0.3);
  add_box(&catalog, "box5_light", Eigen::Vector3d::Constant(0.05), 0.1);
  return catalog;
}

inline Pose make_pose(const Eigen::Vector3d& p, double yaw = 0.0) {
  Pose T = Pose::Identity();
  T.translation() = p;
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

inline sim::Scene one_object_scene(const std::string& id, const Pose& T) {
  sim::Scene s;
  s.name = "test-" + id;
  s.objects.push_back({id, T});
  s.target_index = -1;
  return s;
}

}  // namespace nbvgrasp::test
