#pragma once

#include <Eigen/Core>

namespace nbvgrasp {

/// Pinhole camera model without distortion, OpenCV convention: the optical frame has x right, y
/// down, z forward, and pixel (u, v) = (column, row) has its centre at integer coordinates, so a
/// point on the optical axis projects to (cx, cy). The pixel that sees the ray through (u, v) is
/// round(u), round(v).
struct PinholeIntrinsics {
  int width = 640;
  int height = 480;
  double fx = 384.2;
  double fy = 384.2;
  double cx = 319.5;
  double cy = 236.4;

  /// Throws InputError when the size is not positive or a focal length/centre is not finite and
  /// positive.
  void validate() const;

  Eigen::Matrix3d matrix() const;

  /// Projects a point in camera coordinates to continuous pixel coordinates; requires p.z() > 0.
  Eigen::Vector2d project(const Eigen::Vector3d& p_camera) const {
    return Eigen::Vector2d(fx * p_camera.x() / p_camera.z() + cx,
                           fy * p_camera.y() / p_camera.z() + cy);
  }
  /// Camera-frame point at depth z (along the optical axis, not along the ray) seen at pixel (u,
  /// v).
  Eigen::Vector3d back_project(double u, double v, double z) const {
    return Eigen::Vector3d((u - cx) * z / fx, (v - cy) * z / fy, z);
  }
  /// Unnormalised ray direction through pixel (u, v) with z component 1.
  Eigen::Vector3d ray(double u, double v) const {
    return Eigen::Vector3d((u - cx) / fx, (v - cy) / fy, 1.0);
  }
  bool in_image(const Eigen::Vector2d& uv) const {
    return uv.x() > -0.5 && uv.y() > -0.5 && uv.x() < width - 0.5 && uv.y() < height - 0.5;
  }

  /// The same camera with the image scaled by `factor` (e.g. 0.25 for a quarter-resolution grid).
  PinholeIntrinsics scaled(double factor) const;
};

}  // namespace nbvgrasp
