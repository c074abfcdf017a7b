#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/camera.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/image.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::sim {

/// Instance image convention: 0 = background (no return), 1 = table, 2 + i = scene object i.
constexpr std::uint16_t kBackgroundLabel = 0;
constexpr std::uint16_t kTableLabel = 1;
constexpr std::uint16_t kFirstObjectLabel = 2;
inline std::uint16_t object_label(int object_index) {
  return static_cast<std::uint16_t>(kFirstObjectLabel + object_index);
}
/// Scene object index of an instance label, or -1 for background and table.
inline int object_index_of_label(std::uint16_t label) {
  return label >= kFirstObjectLabel ? static_cast<int>(label - kFirstObjectLabel) : -1;
}

/// One rendered camera frame.
struct RgbdFrame {
  DepthImage depth;  ///< z along the optical axis (m); 0 = no return (nothing or outside near/far)
  InstanceImage instance;  ///< see kBackgroundLabel / kTableLabel / object_label
  /// Catalog colour x (0.35 + 0.65 |cos|), cos between the face normal and the view direction to
  /// the face centroid (flat shading, headlight); empty when not requested.
  RgbImage rgb;
  PinholeIntrinsics intrinsics;
  Pose T_world_camera = Pose::Identity();
};

/// What render() fills in; depth and instance are always rendered.
enum class RenderChannels { kAll, kDepthInstance };

struct RendererOptions {
  bool render_table = true;
  /// The table is the rectangle [table_min, table_max] of the plane z = 0 (world frame).
  Eigen::Vector2d table_min{0.2, -0.4};
  Eigen::Vector2d table_max{0.8, 0.4};
  Eigen::Vector3d table_color{0.62, 0.52, 0.40};  ///< sRGB in [0, 1]
  Eigen::Vector3d background_color{0.0, 0.0, 0.0};
};

/// CPU z-buffer rasterizer of a scene's catalog render meshes plus the table.
///
/// Pixel (u, v) samples the ray through the integer pixel coordinates (u, v) (PinholeIntrinsics
/// convention); a pixel is covered by a triangle when that ray hits it (top-left rule on shared
/// edges), and its depth is the exact depth of the triangle's plane along that ray. Object meshes
/// are closed and outward-oriented, so back faces are culled; the table is two-sided. Geometry is
/// clipped at the near plane; depths outside [near, far] are no return.
///
/// Thread safety: concurrent const render() calls are safe; set_object_pose() must not run
/// concurrently with render().
class RgbdRenderer {
 public:
  /// Loads (through the catalog cache) the render mesh of every scene object. Throws InputError for
  /// an unknown id or an invalid pose.
  RgbdRenderer(const Scene& scene, const ObjectCatalog& catalog,
               const RendererOptions& options = {});

  /// Scene objects (the table is not counted).
  int num_objects() const;
  const Pose& object_pose(int i) const;
  /// Moves object i (physics moves objects during trials). Throws InputError on a bad index or
  /// pose.
  void set_object_pose(int i, const Pose& T_world_object);
  /// Total triangles drawn per frame (objects + table).
  std::size_t num_triangles() const;

  /// Renders depth, instance and (for RenderChannels::kAll) RGB in one geometry pass.
  /// Throws InputError on invalid intrinsics or near/far (need 0 < near < far, near >= 1e-4 m).
  RgbdFrame render(const Pose& T_world_camera, const PinholeIntrinsics& K, double near, double far,
                   RenderChannels channels = RenderChannels::kAll) const;
  /// Same, into `frame`, reusing its image storage (no allocation when the size is unchanged: use
  /// this in loops; a fresh 640 x 480 frame costs about as much in page faults as the
  /// rasterization).
  void render(const Pose& T_world_camera, const PinholeIntrinsics& K, double near, double far,
              RgbdFrame& frame, RenderChannels channels = RenderChannels::kAll) const;

 private:
  struct ObjectMesh {
    std::vector<Eigen::Vector3f> vertices;  ///< object frame
    std::vector<std::array<int, 3>> faces;
    Eigen::Vector3f color;                                   ///< sRGB in [0, 1]
    Eigen::Vector3d bound_center = Eigen::Vector3d::Zero();  ///< bounding sphere, object frame
    double bound_radius = 0.0;
    Pose T_world_object = Pose::Identity();
    bool two_sided = false;
  };
  RendererOptions options_;
  std::vector<ObjectMesh> objects_;  ///< scene objects, then the table (if rendered)
  std::size_t max_vertices_ = 0;
};

}  // namespace nbvgrasp::sim
