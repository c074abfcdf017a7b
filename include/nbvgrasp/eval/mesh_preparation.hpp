#pragma once

#include <functional>
#include <string>
#include <vector>

#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/core/triangle_mesh.hpp"

namespace nbvgrasp::eval {

/// Reads a raw triangle mesh in any format CGAL's polygon-soup reader knows (OBJ, STL, PLY, OFF).
/// Throws InputError naming the file when it cannot be read or has no faces.
TriangleMesh read_raw_mesh(const std::string& path);

struct MeshPreparationOptions {
  int max_collision_faces = 1500;
  /// Alpha-wrap parameters relative to the bounding-box diagonal (collision mesh, and render mesh
  /// when it cannot be repaired).
  double wrap_alpha_relative = 1.0 / 60.0;
  double wrap_offset_relative = 1.0 / 1500.0;
};

struct PreparedMesh {
  TriangleMesh render;               ///< closed, oriented, full detail
  TriangleMesh collision;            ///< closed 2-manifold, at most max_collision_faces faces
  std::vector<std::string> repairs;  ///< what was done, for the log
};

/// Repairs a raw mesh into a render mesh (merge duplicate points, drop degenerate faces, orient,
/// alpha-wrap only when that is not enough) and builds a simplified collision mesh (alpha wrap,
/// then Garland-Heckbert edge collapse). Throws InputError naming `name` when no valid mesh
/// results.
PreparedMesh prepare_mesh(const TriangleMesh& raw, const std::string& name,
                          const MeshPreparationOptions& options = {});

/// One raw object to prepare.
struct RawObject {
  std::string id;
  std::string class_name;
  std::string mesh_path;
  double mass = 0.0;
  Eigen::Vector3d color = Eigen::Vector3d::Constant(0.5);
  std::string source;
};

/// Reads the raw objects listed in `<dir>/objects.json` (fields id, name, file, mass_kg, mean_rgb).
std::vector<RawObject> read_raw_object_list(const std::string& dir);

struct PrepareReport {
  std::vector<std::string> prepared;
  std::vector<std::pair<std::string, std::string>> skipped;  ///< id, reason
};

/// Prepares every raw object into `out_dir` (<id>.render.ply, <id>.collision.ply, catalog.json).
/// Meshes are re-centred on their uniform-density centre of mass. An object whose mesh cannot be
/// repaired is skipped and reported, never written broken. `log` receives one line per object.
PrepareReport prepare_objects(const std::vector<RawObject>& objects, const std::string& out_dir,
                              const MeshPreparationOptions& options,
                              const std::function<void(const std::string&)>& log = {});

}  // namespace nbvgrasp::eval
