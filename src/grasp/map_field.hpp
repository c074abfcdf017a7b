#pragma once

// Internal to the grasp module: the TSDF as the analytic and learned detectors read it.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/voxel_grid.hpp"
#include "nbvgrasp/perception/trilinear_sampler.hpp"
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
        table_height_(table_height),
        sampler_(grid_) {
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
    if (!sampler_.cell(p, base, f)) return clamp_;
    return sampler_.interpolate(field.data(), base, f);
  }

  // Gradient of the trilinear interpolant of `field` (per metre); zero outside the grid.
  Eigen::Vector3d gradient(const std::vector<float>& field, const Eigen::Vector3d& p) const {
    int base[3];
    double f[3];
    if (!sampler_.cell(p, base, f)) return Eigen::Vector3d::Zero();
    return sampler_.gradient(field.data(), base, f);
  }

  // State of the voxel containing p; outside the grid: free (the table is the caller's test).
  std::uint8_t state(const Eigen::Vector3d& p) const {
    return grid_state((p.x() - origin_.x()) * inv_h_, (p.y() - origin_.y()) * inv_h_,
                      (p.z() - origin_.z()) * inv_h_);
  }
  // state() of the point at grid coordinates (p - origin) / voxel, computed as there.
  std::uint8_t grid_state(double gx, double gy, double gz) const {
    if (!(gx >= 0 && gy >= 0 && gz >= 0 && gx < n_ && gy < n_ && gz < n_)) return kFree;
    return state_[lin(static_cast<int>(gx), static_cast<int>(gy), static_cast<int>(gz))];
  }
  std::uint8_t voxel_state(int i, int j, int k) const { return state_[lin(i, j, k)]; }
  const Eigen::Vector3d& origin() const { return origin_; }
  double inv_voxel_size() const { return inv_h_; }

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
  perception::TrilinearSampler sampler_;
};

}  // namespace nbvgrasp::grasp::detail
