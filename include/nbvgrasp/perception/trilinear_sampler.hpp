#pragma once

#include <algorithm>
#include <cstddef>

#include <Eigen/Core>

#include "nbvgrasp/core/voxel_grid.hpp"

namespace nbvgrasp::perception {

/// Trilinear interpolation between voxel centres, and the gradient of that interpolant, over any
/// per-voxel float field of a grid (C order [x][y][z], as TsdfVolume stores its values). The one
/// sampler of the map (TsdfVolume::interpolate / gradient) and of the grasp detectors' reading of
/// it. Header-only: the detectors call it millions of times per map.
class TrilinearSampler {
 public:
  explicit TrilinearSampler(const GridSpec& grid)
      : n_(grid.resolution()), inv_h_(1.0 / grid.voxel_size()), origin_(grid.origin()) {}

  /// The cell of p: base index and fractions in [0, 1]. Points between the outermost centres and
  /// the grid's faces are clamped onto those centres (*clamped = true). False outside the grid.
  bool cell(const Eigen::Vector3d& p, int* base, double* f, bool* clamped = nullptr) const {
    const double gx = (p.x() - origin_.x()) * inv_h_, gy = (p.y() - origin_.y()) * inv_h_,
                 gz = (p.z() - origin_.z()) * inv_h_;
    const double hi = n_;
    if (!(gx >= 0.0 && gy >= 0.0 && gz >= 0.0 && gx <= hi && gy <= hi && gz <= hi))
      return false;  // or NaN
    const double top = n_ - 1;
    const double raw[3] = {gx - 0.5, gy - 0.5, gz - 0.5};
    bool any_clamped = false;
    for (int a = 0; a < 3; ++a) {
      const double g = std::min(std::max(raw[a], 0.0), top);
      any_clamped = any_clamped || g != raw[a];
      const int i = std::min(static_cast<int>(g), n_ - 2);
      base[a] = i;
      f[a] = g - i;
    }
    if (clamped) *clamped = any_clamped;
    return true;
  }

  /// Interpolated value in the cell (base, f) of cell().
  double interpolate(const float* c, const int* base, const double* f) const {
    const std::size_t nn = static_cast<std::size_t>(n_);
    const std::size_t i0 = (static_cast<std::size_t>(base[0]) * nn + base[1]) * nn + base[2];
    const std::size_t dx = nn * nn, dy = nn;
    const double c00 = c[i0] * (1 - f[2]) + c[i0 + 1] * f[2];
    const double c01 = c[i0 + dy] * (1 - f[2]) + c[i0 + dy + 1] * f[2];
    const double c10 = c[i0 + dx] * (1 - f[2]) + c[i0 + dx + 1] * f[2];
    const double c11 = c[i0 + dx + dy] * (1 - f[2]) + c[i0 + dx + dy + 1] * f[2];
    const double c0 = c00 * (1 - f[1]) + c01 * f[1];
    const double c1 = c10 * (1 - f[1]) + c11 * f[1];
    return c0 * (1 - f[0]) + c1 * f[0];
  }

  /// Gradient of the interpolant (per metre) in the cell (base, f) of cell().
  Eigen::Vector3d gradient(const float* field, const int* base, const double* f) const {
    double c[2][2][2];
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b)
        for (int d = 0; d < 2; ++d) c[a][b][d] = field[lin(base[0] + a, base[1] + b, base[2] + d)];
    auto w = [](int bit, double t) { return bit ? t : 1.0 - t; };
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (int b = 0; b < 2; ++b)
      for (int d = 0; d < 2; ++d) g.x() += (c[1][b][d] - c[0][b][d]) * w(b, f[1]) * w(d, f[2]);
    for (int a = 0; a < 2; ++a)
      for (int d = 0; d < 2; ++d) g.y() += (c[a][1][d] - c[a][0][d]) * w(a, f[0]) * w(d, f[2]);
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) g.z() += (c[a][b][1] - c[a][b][0]) * w(a, f[0]) * w(b, f[1]);
    return g * inv_h_;
  }

  /// Smoother gradient for surface normals: central differences at the 8 cell corners (one-sided
  /// where the outer neighbour is outside the grid or has zero weight), blended trilinearly. The
  /// map's normals use it; the detectors use gradient(), which needs no weights (they read hidden
  /// interior as material) and which their learned model was trained with.
  Eigen::Vector3d central_gradient(const float* values, const float* weights, const int* base,
                                   const double* f) const {
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (int c = 0; c < 8; ++c) {
      const int bits[3] = {c & 1, (c >> 1) & 1, (c >> 2) & 1};
      const int v[3] = {base[0] + bits[0], base[1] + bits[1], base[2] + bits[2]};
      const double w =
          (bits[0] ? f[0] : 1 - f[0]) * (bits[1] ? f[1] : 1 - f[1]) * (bits[2] ? f[2] : 1 - f[2]);
      if (w == 0.0) continue;
      const float here = values[lin(v[0], v[1], v[2])];
      Eigen::Vector3d gc;
      for (int a = 0; a < 3; ++a) {
        // The in-cell neighbour along axis a exists; the outer one may not.
        int inner[3] = {v[0], v[1], v[2]}, outer[3] = {v[0], v[1], v[2]};
        inner[a] += bits[a] ? -1 : 1;
        outer[a] += bits[a] ? 1 : -1;
        const double in_diff =
            (values[lin(inner[0], inner[1], inner[2])] - here) * (bits[a] ? -1.0 : 1.0);
        const bool outer_ok =
            outer[a] >= 0 && outer[a] < n_ && weights[lin(outer[0], outer[1], outer[2])] > 0.0f;
        if (outer_ok) {
          const double out_diff =
              (here - values[lin(outer[0], outer[1], outer[2])]) * (bits[a] ? -1.0 : 1.0);
          gc[a] = 0.5 * (in_diff + out_diff);
        } else {
          gc[a] = in_diff;
        }
      }
      g += w * gc;
    }
    return g * inv_h_;
  }

  std::size_t lin(int i, int j, int k) const {
    return (static_cast<std::size_t>(i) * n_ + j) * n_ + k;
  }

 private:
  int n_;
  double inv_h_;
  Eigen::Vector3d origin_;
};

}  // namespace nbvgrasp::perception
