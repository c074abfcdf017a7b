#include "nbvgrasp/eval/visibility.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::eval {

std::vector<Eigen::Vector3d> sample_surface(const TriangleMesh& mesh, int count, Rng& rng) {
  if (count < 1)
    throw InputError("sample_surface: count " + std::to_string(count) + " must be >= 1");
  std::vector<double> cumulative;
  cumulative.reserve(mesh.faces.size());
  double total = 0.0;
  const int nv = static_cast<int>(mesh.vertices.size());
  for (const auto& f : mesh.faces) {
    for (int k = 0; k < 3; ++k)
      if (f[k] < 0 || f[k] >= nv) throw InputError("sample_surface: face index out of range");
    const Eigen::Vector3d& a = mesh.vertices[f[0]];
    total += 0.5 * (mesh.vertices[f[1]] - a).cross(mesh.vertices[f[2]] - a).norm();
    cumulative.push_back(total);
  }
  if (!(total > 0.0) || !std::isfinite(total))
    throw InputError("sample_surface: the mesh has no surface area");
  std::vector<Eigen::Vector3d> points;
  points.reserve(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    const double r = uniform(rng, 0.0, total);
    std::size_t f = static_cast<std::size_t>(
        std::upper_bound(cumulative.begin(), cumulative.end(), r) - cumulative.begin());
    f = std::min(f, cumulative.size() - 1);
    // Uniform in the triangle: fold the unit square onto it.
    double u = uniform(rng), v = uniform(rng);
    if (u + v > 1.0) {
      u = 1.0 - u;
      v = 1.0 - v;
    }
    const auto& tri = mesh.faces[f];
    const Eigen::Vector3d& a = mesh.vertices[tri[0]];
    points.push_back(a + u * (mesh.vertices[tri[1]] - a) + v * (mesh.vertices[tri[2]] - a));
  }
  return points;
}

VisibilityResult target_visibility(const SceneGeometry& scene, int target,
                                   const Pose& T_world_camera, const PinholeIntrinsics& K, Rng& rng,
                                   const VisibilityOptions& options) {
  if (target < 0 || target >= scene.object_count()) {
    std::ostringstream os;
    os << "visibility: target index " << target << " is not one of the scene's "
       << scene.object_count() << " objects";
    throw InputError(os.str());
  }
  K.validate();
  if (!is_valid_pose(T_world_camera)) throw InputError("visibility: the camera pose is invalid");
  if (options.samples < 1) throw InputError("visibility: samples must be >= 1");
  if (!(options.near >= 0.0) || !(options.far > options.near) || !std::isfinite(options.far))
    throw InputError("visibility: need 0 <= near < far (finite)");
  if (!(options.epsilon >= 0.0)) throw InputError("visibility: epsilon must be >= 0");

  VisibilityResult result;
  const SceneGeometry::Object& obj = scene.object(target);
  // Sampled in the object frame (area is invariant under the rigid pose) and then posed.
  result.points = sample_surface(obj.query->mesh(), options.samples, rng);
  for (auto& p : result.points) p = obj.T_world_object * p;
  result.samples = options.samples;
  result.visible_mask.assign(result.points.size(), 0);

  const Pose T_camera_world = T_world_camera.inverse();
  const Eigen::Vector3d eye = T_world_camera.translation();
  for (std::size_t s = 0; s < result.points.size(); ++s) {
    const Eigen::Vector3d& p = result.points[s];
    const Eigen::Vector3d pc = T_camera_world * p;
    if (!(pc.z() >= options.near && pc.z() <= options.far) || pc.z() <= 0.0 ||
        !K.in_image(K.project(pc))) {
      ++result.outside_frustum;
      continue;
    }
    const Eigen::Vector3d to_point = p - eye;
    const double length = to_point.norm();
    if (length <= options.epsilon) {
      ++result.outside_frustum;
      continue;
    }
    const Eigen::Vector3d end = eye + to_point * ((length - options.epsilon) / length);
    bool blocked = scene.segment_hits_table(eye, end);
    for (int i = 0; i < scene.object_count() && !blocked; ++i)
      if (i != target) blocked = scene.segment_hits_object(i, eye, end);
    if (blocked) {
      ++result.occluded_by_scene;
    } else if (scene.segment_hits_object(target, eye, end)) {
      ++result.self_occluded;
    } else {
      ++result.visible;
      result.visible_mask[s] = 1;
    }
  }
  return result;
}

double occluded_fraction(const SceneGeometry& scene, int target, const Pose& T_world_camera,
                         const PinholeIntrinsics& K, int samples, Rng& rng) {
  VisibilityOptions options;
  options.samples = samples;
  return target_visibility(scene, target, T_world_camera, K, rng, options).occluded_fraction();
}

}  // namespace nbvgrasp::eval
