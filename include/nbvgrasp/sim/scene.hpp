#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/core/voxel_grid.hpp"

namespace nbvgrasp::sim {

/// One object placed in a scene.
struct SceneObject {
  std::string id;       ///< catalog id, e.g. "005_tomato_soup_can"
  Pose T_world_object;  ///< object frame = COM frame of the prepared catalog meshes
};

/// A table-top scene: the table is the plane z = 0 (world = Panda base frame), objects rest on it.
/// Scenes are JSON files (docs/SCENES.md) so that both physics engines can load the same settled
/// scene.
struct Scene {
  std::string name;
  std::vector<SceneObject> objects;
  int target_index = -1;     ///< index into objects; -1 = no target chosen
  std::string target_class;  ///< text prompt of the target; equals the catalog class of the target
  double occlusion = -1;  ///< measured target occlusion from the initial view in [0, 1]; -1 unknown
  std::uint64_t seed = 0;  ///< seed the scene was generated with (0 for hand-made scenes)
};

/// Largest allowed |norm - 1| of a quaternion in a scene file (it is then normalised).
constexpr double kSceneQuaternionTolerance = 1e-4;
/// How far (m) the lowest render-mesh vertex of an object may lie below the table plane z = 0.
constexpr double kSceneBelowTableTolerance = 0.002;

/// Checks a scene against the catalog: every id known, poses finite with orthonormal rotation, no
/// object more than kSceneBelowTableTolerance below the table (posed render-mesh lowest vertex),
/// target index in range and target class equal to the catalog class. Throws InputError "<source>:
/// <field>: <problem>".
void validate_scene(const Scene& scene, const ObjectCatalog& catalog,
                    const std::string& source = "scene");

/// Parses scene JSON text; `source` (usually the file name) prefixes every error. Validates as
/// validate_scene. An empty target_class with a target index is filled in from the catalog.
Scene scene_from_json(const std::string& text, const std::string& source,
                      const ObjectCatalog& catalog);

/// Reads and validates a scene file. Throws InputError naming the file and the field,
/// e.g. "scene.json: objects[2].pose.quaternion: norm 0.98 is not 1".
Scene load_scene(const std::string& path, const ObjectCatalog& catalog);

/// Serialises with a fixed key order and round-trip numbers, so equal scenes give identical bytes
/// and scene_from_json(scene_to_json(s)) == s.
std::string scene_to_json(const Scene& scene);

/// Writes scene_to_json to `path`; throws InputError when the file cannot be written.
void save_scene(const std::string& path, const Scene& scene);

/// The target's ground-truth box in voxels (geometric-bbox's given box): the bounds of its render
/// mesh at `T_world_target`, clipped to the grid. Throws InputError when the scene has no target.
VoxelBox ground_truth_target_box(const Scene& scene, const ObjectCatalog& catalog,
                                 const GridSpec& grid, const Pose& T_world_target);
/// Same at the scene file's pose of the target.
VoxelBox ground_truth_target_box(const Scene& scene, const ObjectCatalog& catalog,
                                 const GridSpec& grid);

}  // namespace nbvgrasp::sim
