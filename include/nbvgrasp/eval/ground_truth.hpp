#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/aabb.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/triangle_mesh.hpp"
#include "nbvgrasp/core/voxel_grid.hpp"

namespace nbvgrasp::eval {

/// Exact geometric queries on one closed triangle mesh in its own frame: inside test (CGAL
/// Side_of_triangle_mesh), segment blocking and ray casting (CGAL AABB_tree do_intersect /
/// first_intersection, exact predicates) and closest point / distance (a nearest-first
/// bounding-volume hierarchy, exact point-triangle distances). Keeps its own copy of the mesh, so
/// it may outlive the TriangleMesh it was built from. Queries are const and thread safe.
class MeshQuery {
 public:
  /// Builds the AABB tree. Throws InputError when the mesh is empty, not closed or has invalid
  /// indices.
  explicit MeshQuery(const TriangleMesh& mesh);
  ~MeshQuery();
  MeshQuery(const MeshQuery&) = delete;
  MeshQuery& operator=(const MeshQuery&) = delete;

  /// Tight bounds of the vertices, mesh frame.
  const Aabb& bounds() const { return bounds_; }
  std::size_t face_count() const;
  /// The mesh as given (vertices in the mesh frame).
  const TriangleMesh& mesh() const { return mesh_; }

  /// True when p lies strictly inside or on the surface.
  bool inside(const Eigen::Vector3d& p) const;
  /// Unsigned distance from p to the surface (m).
  double distance(const Eigen::Vector3d& p) const;
  /// Closest surface point to p. `hint` must be a point of the surface (e.g. the answer of a query
  /// at a nearby point); it bounds the search and so only speeds it up.
  Eigen::Vector3d closest_point(const Eigen::Vector3d& p) const;
  Eigen::Vector3d closest_point(const Eigen::Vector3d& p, const Eigen::Vector3d& hint) const;
  /// Signed distance: negative inside (m).
  double signed_distance(const Eigen::Vector3d& p) const;
  /// True when the closed segment [a, b] touches any triangle.
  bool segment_hits(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const;
  /// Parameter t >= 0 of the first hit of origin + t * direction, or a negative value when it
  /// misses.
  double first_hit(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  TriangleMesh mesh_;
  Aabb bounds_;
};

/// MeshQuery objects shared by address: building the trees of a large mesh is costly
/// (docs/PERFORMANCE.md, "Measurements behind the code"), so callers that evaluate many scenes over
/// the same catalog meshes (scene generation, experiments) keep one cache. Keyed by the
/// TriangleMesh's address: the meshes must stay alive and unchanged while the cache is used
/// (ObjectCatalog's cached meshes do). Thread safe.
class MeshQueryCache {
 public:
  std::shared_ptr<const MeshQuery> get(const TriangleMesh& mesh);
  std::size_t size() const;

 private:
  mutable std::mutex mutex_;
  std::map<const TriangleMesh*, std::shared_ptr<const MeshQuery>> queries_;
};

/// One object of a scene: a closed mesh in its object frame and where it sits in the world.
struct PosedMesh {
  const TriangleMesh* mesh = nullptr;
  Pose T_world_object = Pose::Identity();
};

/// The scene's geometry for ground truth and visibility: posed objects (object i gets label 1 + i)
/// and optionally the table, the solid half-space z <= table_height (DESIGN section 2: the table
/// top is z = 0).
class SceneGeometry {
 public:
  struct Object {
    std::shared_ptr<const MeshQuery> query;
    Pose T_world_object = Pose::Identity();
    Pose T_object_world = Pose::Identity();
    Aabb world_bounds;  ///< tight world box of the posed vertices
  };

  /// Throws InputError when a mesh pointer is null, a pose is invalid or a mesh is not closed.
  /// With a cache, trees are shared with other scenes using the same meshes. The objects' search
  /// trees are built in parallel (TBB).
  explicit SceneGeometry(const std::vector<PosedMesh>& objects, bool with_table = true,
                         double table_height = 0.0, MeshQueryCache* cache = nullptr);

  int object_count() const { return static_cast<int>(objects_.size()); }
  const Object& object(int i) const { return objects_.at(static_cast<std::size_t>(i)); }
  bool with_table() const { return with_table_; }
  double table_height() const { return table_height_; }

  /// The posed mesh of object i in world coordinates.
  TriangleMesh world_mesh(int i) const;
  /// True when the segment [a, b] (world) touches object i.
  bool segment_hits_object(int i, const Eigen::Vector3d& a, const Eigen::Vector3d& b) const;
  /// True when the segment [a, b] enters the table (either end strictly below the table top).
  bool segment_hits_table(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const;

 private:
  std::vector<Object> objects_;
  bool with_table_ = true;
  double table_height_ = 0.0;
};

/// Ground-truth voxel label of the table (voxel centre below the table top and in no object).
/// Objects are 1 + index, free space is 0. (The renderer's instance images use another numbering:
/// perception::kTableLabel = 1, objects from 2.)
constexpr std::int32_t kTableVoxelLabel = -1;

struct GroundTruthOptions {
  /// The signed distance is exact within this band and clamped to +-band beyond it (m). It must be
  /// at least the TSDF truncation the volume is compared with (default: 4 voxels of 7.5 mm, DESIGN
  /// section 3).
  double sdf_band = 0.03;
};

/// Ground truth of one scene at the voxel centres of a grid, computed once per scene and then read
/// by every metric (a trial evaluates its map after each view against the same volume).
///
/// Conventions (docs/EVALUATION.md):
/// - label(v): 0 free, 1 + i when the centre is inside object i (the deepest one if objects
///   interpenetrate), kTableVoxelLabel when below the table top and in no object. occupied(v) =
///   label != 0.
/// - sdf(v): signed distance in metres to the nearest surface of the union of the objects and the
/// table,
///   NEGATIVE INSIDE, clamped to [-band, band]. The TSDF stores the opposite-looking convention
///   "positive = free side", which agrees: positive outside/free, negative inside/behind the
///   surface. The union's distance is the minimum of the per-solid signed distances (exact outside;
///   inside an overlap it is a bound).
/// - surface_voxels(i): voxels whose centre is within half a voxel diagonal of object i's surface,
///   |sdf_i(v)| <= voxel_size * sqrt(3) / 2. Every voxel that contains a point of the surface is
///   one (plus a few whose circumscribed ball, but not the cube, touches the surface).
class GroundTruthVolume {
 public:
  GroundTruthVolume() = default;

  const GridSpec& grid() const { return grid_; }
  double sdf_band() const { return band_; }
  int object_count() const { return static_cast<int>(surface_.size()); }

  std::int32_t label(const VoxelIndex& v) const { return labels_[grid_.linear(v)]; }
  bool occupied(const VoxelIndex& v) const { return label(v) != 0; }
  float sdf(const VoxelIndex& v) const { return sdf_[grid_.linear(v)]; }
  /// Storage in GridSpec::linear order.
  const std::vector<std::int32_t>& labels() const { return labels_; }
  const std::vector<float>& sdf_values() const { return sdf_; }

  /// Sorted linear indices of object i's surface voxels.
  const std::vector<std::uint32_t>& surface_voxels(int i) const {
    return surface_.at(static_cast<std::size_t>(i));
  }
  /// Number of voxels labelled 1 + i.
  std::size_t occupied_count(int i) const {
    return occupied_counts_.at(static_cast<std::size_t>(i));
  }
  /// World box of object i's posed mesh.
  const Aabb& object_bounds(int i) const { return bounds_.at(static_cast<std::size_t>(i)); }
  /// The voxels any point of object i can fall into: voxel_of(min) .. voxel_of(max), clipped to the
  /// grid (empty when the object lies outside the grid). The true target box that B_t is compared
  /// with.
  VoxelBox object_box(int i) const;

 private:
  friend GroundTruthVolume compute_ground_truth(const SceneGeometry&, const GridSpec&,
                                                const GroundTruthOptions&);
  GridSpec grid_;
  double band_ = 0.0;
  std::vector<std::int32_t> labels_;
  std::vector<float> sdf_;
  std::vector<std::vector<std::uint32_t>> surface_;
  std::vector<std::size_t> occupied_counts_;
  std::vector<Aabb> bounds_;
};

/// Computes the ground truth at the centres of `grid`. Per object only the voxels within its world
/// box grown by the band are visited; distances use the 1-Lipschitz bound |d(p) - d(q)| <= |p - q|
/// to skip queries that are certain to be clamped, and inside tests are only made where the sign
/// can change. Slabs of constant x run in parallel (TBB); the result is the same for any number of
/// threads. Throws InputError when the band is not positive.
GroundTruthVolume compute_ground_truth(const SceneGeometry& scene, const GridSpec& grid,
                                       const GroundTruthOptions& options = {});

}  // namespace nbvgrasp::eval
