#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/triangle_mesh.hpp"

namespace nbvgrasp {

/// One prepared object. Its meshes are expressed in the object frame: origin at the centre of mass
/// (uniform density), axes of the source scan (z up when resting as scanned).
struct ObjectInfo {
  std::string id;          ///< e.g. "005_tomato_soup_can"
  std::string class_name;  ///< text prompt, e.g. "tomato soup can"
  double mass = 0.0;       ///< kg
  Eigen::Vector3d com =
      Eigen::Vector3d::Zero();  ///< in the object frame (zero for prepared meshes)
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Identity();  ///< about the COM, object axes (kg m^2)
  Eigen::Vector3d bbox_min = Eigen::Vector3d::Zero();     ///< object frame (m)
  Eigen::Vector3d bbox_max = Eigen::Vector3d::Zero();
  Eigen::Vector3d color = Eigen::Vector3d::Constant(0.5);  ///< sRGB in [0, 1]
  double volume = 0.0;                                     ///< m^3
  bool graspable = false;                                  ///< smallest extent below 0.075 m
  std::string render_mesh;     ///< file name, relative to the catalog directory
  std::string collision_mesh;  ///< file name, relative to the catalog directory
  std::string source;          ///< provenance of the raw mesh

  Eigen::Vector3d extents() const { return bbox_max - bbox_min; }
};

/// The object catalog (data/objects/catalog.json) with lazily loaded, cached meshes.
/// Thread safety: get()/ids() are safe; mesh loading is guarded by a mutex.
class ObjectCatalog {
 public:
  /// Loads catalog.json; throws InputError naming the file and the entry/field that is wrong.
  static ObjectCatalog load(const std::string& catalog_path);

  ObjectCatalog();
  ~ObjectCatalog();
  ObjectCatalog(ObjectCatalog&&) noexcept;
  ObjectCatalog& operator=(ObjectCatalog&&) noexcept;

  const std::string& directory() const { return directory_; }
  const std::string& path() const { return path_; }
  bool contains(const std::string& id) const { return objects_.count(id) > 0; }
  /// Throws NotFoundError listing the known ids.
  const ObjectInfo& get(const std::string& id) const;
  std::vector<std::string> ids() const;
  std::size_t size() const { return objects_.size(); }

  const TriangleMesh& render_mesh(const std::string& id) const;
  const TriangleMesh& collision_mesh(const std::string& id) const;

  /// Adds an object (used by tests and by `objects prepare`).
  void add(const ObjectInfo& info);
  /// Registers an in-memory mesh for an object instead of reading its file (tests, synthetic
  /// shapes).
  void set_meshes(const std::string& id, TriangleMesh render, TriangleMesh collision);
  void set_directory(const std::string& dir) { directory_ = dir; }

  /// Writes catalog.json (objects sorted by id, stable formatting).
  void save(const std::string& catalog_path) const;

 private:
  struct MeshCache;
  std::string path_;
  std::string directory_;
  std::map<std::string, ObjectInfo> objects_;
  std::unique_ptr<MeshCache> cache_;
};

/// Result of checking one catalog object's meshes and inertials.
struct ObjectCheck {
  std::string id;
  std::string file;  ///< the offending file when !ok
  bool ok = true;
  std::string problem;
};

/// Checks every object: both meshes readable, closed, 2-manifold, consistently oriented, positive
/// volume, mass positive and inertia symmetric positive definite (and satisfying the triangle
/// inequality).
std::vector<ObjectCheck> check_catalog(const ObjectCatalog& catalog);

/// The data directory: $NBVGRASP_DATA_DIR if set, else the source tree's data/ baked in at build
/// time.
std::string default_data_dir();

}  // namespace nbvgrasp
