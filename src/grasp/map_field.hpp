#pragma once

// Internal to the grasp module: the TSDF as the analytic and learned detectors read it.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/voxel_grid.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"

namespace nbvgrasp::grasp::detail {

constexpr std::uint8_t kFree = 0;
constexpr std::uint8_t kOccupied = 1;
constexpr std::uint8_t kUnknown = 2;

// The TSDF as the detector reads it. Values are re-truncated to +-(voxel / truncation), i.e. to one
// voxel of distance: a true distance field cannot change by more than that between neighbouring
// centres, and the clamp removes the bias of projective "+1 (far in front)" values that views
// grazing a wall average into the voxels next to it, which would otherwise pull zero crossings a
// voxel into the object. The zero set of accurate values is unchanged. Unobserved voxels are NaN,
// so one check after interpolation suffices.
class MapField {
 public:
  MapField(const perception::TsdfVolume& tsdf, double table_height)
      : grid_(tsdf.grid()),
        n_(grid_.resolution()),
        h_(grid_.voxel_size()),
        inv_h_(1.0 / grid_.voxel_size()),
        origin_(grid_.origin()),
        clamp_(static_cast<float>(std::min(1.0, grid_.voxel_size() / tsdf.truncation()))),
        table_height_(table_height) {
    const std::size_t count = grid_.voxel_count();
    values_.resize(count);
    inside_.resize(count);
    state_.resize(count);
    const auto& v = tsdf.values();
    const auto& w = tsdf.weights();
    const float nan = std::numeric_limits<float>::quiet_NaN();
    for (std::size_t i = 0; i < count; ++i) {
      const int k = static_cast<int>(i % n_);
      const double zc = origin_.z() + (k + 0.5) * h_;
      if (w[i] > 0.0f) {
        values_[i] = std::clamp(v[i], -clamp_, clamp_);
        state_[i] = v[i] > 0.0f ? kFree : kOccupied;
      } else {
        values_[i] = nan;
        state_[i] = kUnknown;
      }
      if (zc < table_height_) state_[i] = kOccupied;
      inside_[i] = std::isnan(values_[i]) ? -clamp_ : values_[i];
    }
  }

  const GridSpec& grid() const { return grid_; }
  double voxel_size() const { return h_; }

  // Trilinear interpolation between voxel centres (clamped to the outermost centres inside the
  // grid). NaN when a corner is unobserved. Outside the grid: +clamp (free; the table is the
  // caller's test).
  double value(const Eigen::Vector3d& p) const { return interpolate(values_, p); }
  // As value(), with unobserved voxels read as material (-clamp): the hidden interior behind
  // observed surfaces. Used where the fingers do not go (inside the object) and for contact
  // normals.
  double value_inside(const Eigen::Vector3d& p) const { return interpolate(inside_, p); }
  Eigen::Vector3d gradient_inside(const Eigen::Vector3d& p) const { return gradient(inside_, p); }

  double interpolate(const std::vector<float>& field, const Eigen::Vector3d& p) const {
    int base[3];
    double f[3];
    if (!cell(p, base, f)) return clamp_;
    const std::size_t nn = static_cast<std::size_t>(n_);
    const std::size_t i0 = (static_cast<std::size_t>(base[0]) * nn + base[1]) * nn + base[2];
    const float* c = field.data();
    const std::size_t dx = nn * nn, dy = nn;
    const double c00 = c[i0] * (1 - f[2]) + c[i0 + 1] * f[2];
    const double c01 = c[i0 + dy] * (1 - f[2]) + c[i0 + dy + 1] * f[2];
    const double c10 = c[i0 + dx] * (1 - f[2]) + c[i0 + dx + 1] * f[2];
    const double c11 = c[i0 + dx + dy] * (1 - f[2]) + c[i0 + dx + dy + 1] * f[2];
    const double c0 = c00 * (1 - f[1]) + c01 * f[1];
    const double c1 = c10 * (1 - f[1]) + c11 * f[1];
    return c0 * (1 - f[0]) + c1 * f[0];
  }

  // Gradient of the trilinear interpolant of `field` (per metre); zero outside the grid.
  Eigen::Vector3d gradient(const std::vector<float>& field, const Eigen::Vector3d& p) const {
    int base[3];
    double f[3];
    if (!cell(p, base, f)) return Eigen::Vector3d::Zero();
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

  // State of the voxel containing p; outside the grid: free (the table is the caller's test).
  std::uint8_t state(const Eigen::Vector3d& p) const {
    const double gx = (p.x() - origin_.x()) * inv_h_;
    const double gy = (p.y() - origin_.y()) * inv_h_;
    const double gz = (p.z() - origin_.z()) * inv_h_;
    if (!(gx >= 0 && gy >= 0 && gz >= 0 && gx < n_ && gy < n_ && gz < n_)) return kFree;
    return state_[lin(static_cast<int>(gx), static_cast<int>(gy), static_cast<int>(gz))];
  }

  bool observed(const Eigen::Vector3d& p) const {
    const double gx = (p.x() - origin_.x()) * inv_h_;
    const double gy = (p.y() - origin_.y()) * inv_h_;
    const double gz = (p.z() - origin_.z()) * inv_h_;
    if (!(gx >= 0 && gy >= 0 && gz >= 0 && gx < n_ && gy < n_ && gz < n_)) return false;
    return !std::isnan(
        values_[lin(static_cast<int>(gx), static_cast<int>(gy), static_cast<int>(gz))]);
  }

  // Precise occupancy for hand parts near surfaces: the sign of the interpolant where it is
  // defined, the containing voxel's state elsewhere.
  std::uint8_t fine_state(const Eigen::Vector3d& p) const {
    const double v = value(p);
    if (!std::isnan(v)) return v > 0.0 ? kFree : kOccupied;
    return state(p);
  }

  float raw(int i, int j, int k) const { return values_[lin(i, j, k)]; }
  int resolution() const { return n_; }

 private:
  std::size_t lin(int i, int j, int k) const {
    return (static_cast<std::size_t>(i) * n_ + j) * n_ + k;
  }
  bool cell(const Eigen::Vector3d& p, int* base, double* f) const {
    const double gx = (p.x() - origin_.x()) * inv_h_, gy = (p.y() - origin_.y()) * inv_h_,
                 gz = (p.z() - origin_.z()) * inv_h_;
    const double hi = n_;
    if (!(gx >= 0.0 && gy >= 0.0 && gz >= 0.0 && gx <= hi && gy <= hi && gz <= hi))
      return false;  // or NaN
    const double top = n_ - 1;
    const double g[3] = {std::min(std::max(gx - 0.5, 0.0), top),
                         std::min(std::max(gy - 0.5, 0.0), top),
                         std::min(std::max(gz - 0.5, 0.0), top)};
    for (int a = 0; a < 3; ++a) {
      const int i = std::min(static_cast<int>(g[a]), n_ - 2);
      base[a] = i;
      f[a] = g[a] - i;
    }
    return true;
  }

  GridSpec grid_;
  int n_;
  double h_;
  double inv_h_;
  Eigen::Vector3d origin_;
  float clamp_;
  double table_height_;
  std::vector<float> values_;
  std::vector<float> inside_;
  std::vector<std::uint8_t> state_;
};

}  // namespace nbvgrasp::grasp::detail
