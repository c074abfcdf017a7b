#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/camera.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/rng.hpp"
#include "nbvgrasp/core/triangle_mesh.hpp"
#include "nbvgrasp/eval/ground_truth.hpp"

namespace nbvgrasp::eval {

/// `count` points uniformly distributed over the surface of `mesh` (area weighted: a triangle is
/// chosen with probability proportional to its area, then a uniform point in it). Deterministic for
/// a given generator state. Throws InputError when count < 1 or the mesh has no area.
std::vector<Eigen::Vector3d> sample_surface(const TriangleMesh& mesh, int count, Rng& rng);

struct VisibilityOptions {
  int samples = 1000;  ///< surface samples of the target (>= 1)
  double near = 0.01;  ///< m along the optical axis; closer points are outside the frustum
  double far = 2.0;    ///< m; farther points are outside the frustum (the TSDF's depth limit)
  /// The ray is tested up to `epsilon` (m) short of the sample, so that the triangle the sample
  /// lies on does not hide it.
  double epsilon = 1e-5;
};

/// Why each sample is (not) visible. The classes are exclusive and sum to `samples`:
/// outside_frustum first, then occluded_by_scene (another object or the table blocks the ray), then
/// self_occluded (only the target itself blocks it: back faces and concavities), else visible.
struct VisibilityResult {
  int samples = 0;
  int visible = 0;
  int outside_frustum = 0;
  int occluded_by_scene = 0;
  int self_occluded = 0;
  std::vector<Eigen::Vector3d> points;     ///< the world-frame samples
  std::vector<std::uint8_t> visible_mask;  ///< 1 where points[i] is visible

  /// Occluded fraction as the paper's scene criterion uses it ("at least 70% of its surface is
  /// occluded"): every sample not visible, self-occlusion and samples outside the image included.
  double occluded_fraction() const {
    return samples > 0 ? 1.0 - static_cast<double>(visible) / samples : 1.0;
  }
  double visible_fraction() const {
    return samples > 0 ? static_cast<double>(visible) / samples : 0.0;
  }
};

/// Visibility of object `target` of `scene` from a camera: samples the posed target surface and
/// tests each sample: in front of the camera within [near, far], projecting inside the image, and
/// the segment from the camera centre to it (shortened by epsilon) touches no triangle of any
/// object (target included) and does not enter the table. Throws InputError for a bad target index,
/// invalid intrinsics, pose or options.
VisibilityResult target_visibility(const SceneGeometry& scene, int target,
                                   const Pose& T_world_camera, const PinholeIntrinsics& K, Rng& rng,
                                   const VisibilityOptions& options = {});

/// target_visibility(...).occluded_fraction() with `samples` surface samples.
double occluded_fraction(const SceneGeometry& scene, int target, const Pose& T_world_camera,
                         const PinholeIntrinsics& K, int samples, Rng& rng);

}  // namespace nbvgrasp::eval
