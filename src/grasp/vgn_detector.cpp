// VGN's post-processing and grasp frame (no LibTorch here; the network lives in vgn_network.cpp).
// Follows vgn/src/vgn/detection.py (process, select, select_index) and vgn/src/vgn/grasp.py
// (from_voxel_coordinates); the scipy filters are re-implemented so that results match scipy 1.10
// to the last float where the arithmetic allows (see docs/GRASPING.md).
#include "nbvgrasp/grasp/vgn_detector.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include <Eigen/Geometry>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::grasp {
namespace {

std::size_t cube(int n) {
  return static_cast<std::size_t>(n) * static_cast<std::size_t>(n) * static_cast<std::size_t>(n);
}

// scipy.ndimage._gaussian_kernel1d for order 0: radius int(4 sigma + 0.5), exp(-x^2 / (2 sigma^2))
// normalised. The sum is taken in the order numpy's pairwise summation uses for short arrays
// (eight partial sums, then the rest), so that the weights match numpy's bit for bit.
std::vector<double> gaussian_kernel(double sigma) {
  const int radius = static_cast<int>(4.0 * sigma + 0.5);
  std::vector<double> w(2 * radius + 1);
  for (int x = -radius; x <= radius; ++x)
    w[x + radius] = std::exp(-0.5 / (sigma * sigma) * static_cast<double>(x * x));
  double sum = 0.0;
  if (w.size() < 8) {
    for (double v : w) sum += v;
  } else {
    std::array<double, 8> r{};
    for (int i = 0; i < 8; ++i) r[i] = w[i];
    std::size_t i = 8;
    for (; i + 8 <= w.size(); i += 8)
      for (int k = 0; k < 8; ++k) r[k] += w[i + k];
    sum = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < w.size(); ++i) sum += w[i];
  }
  for (double& v : w) v /= sum;
  return w;
}

// One pass of scipy's correlate1d along `axis` (0 = x, the slowest index) with a symmetric kernel
// and mode "nearest": sums in double in scipy's order (centre, then pairs from the outside in) and
// stores float32, as gaussian_filter does for a float32 array.
void smooth_axis(std::vector<float>* volume, int n, int axis, const std::vector<double>& w) {
  const int r = static_cast<int>(w.size() / 2);
  const std::size_t step_x = static_cast<std::size_t>(n) * n, step_y = n;
  const std::size_t stride = axis == 0 ? step_x : (axis == 1 ? step_y : 1);
  std::vector<double> line(n + 2 * r);
  std::vector<float>& v = *volume;
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) {
      // The two indices that stay fixed along this axis.
      std::size_t base = 0;
      if (axis == 0) base = a * step_y + b;
      if (axis == 1) base = a * step_x + b;
      if (axis == 2) base = a * step_x + b * step_y;
      for (int i = -r; i < n + r; ++i) {
        const int c = std::clamp(i, 0, n - 1);
        line[i + r] = static_cast<double>(v[base + c * stride]);
      }
      for (int i = 0; i < n; ++i) {
        const double* l = &line[i + r];
        double acc = l[0] * w[r];
        for (int j = -r; j < 0; ++j) acc += (l[j] + l[-j]) * w[r + j];
        v[base + i * stride] = static_cast<float>(acc);
      }
    }
}

}  // namespace

void VgnOptions::validate() const {
  auto fail = [](const std::string& field, const std::string& what) {
    throw ConfigError("vgn detector: " + field + " " + what);
  };
  if (!(gaussian_sigma >= 0.0 && gaussian_sigma <= 10.0))
    fail("gaussian_sigma", "must be in [0, 10] voxels");
  if (!(min_width_voxels >= 0.0 && max_width_voxels > min_width_voxels && max_width_voxels < 1e6))
    fail("min_width_voxels/max_width_voxels", "must satisfy 0 <= min < max");
  if (!(quality_threshold >= 0.0 && quality_threshold <= 1.0))
    fail("quality_threshold", "must be in [0, 1]");
  if (nms_size < 1 || nms_size > 40) fail("nms_size", "must be in [1, 40] voxels");
  if (!std::isfinite(position_offset_voxels) || std::abs(position_offset_voxels) > 1.0)
    fail("position_offset_voxels", "must be in [-1, 1]");
  if (!std::isfinite(frame_offset) || std::abs(frame_offset) > 0.5)
    fail("frame_offset", "must be in [-0.5, 0.5] m");
  if (num_threads < 0 || num_threads > 1024) fail("num_threads", "must be in [0, 1024]");
}

VgnVolumes VgnVolumes::zeros(int n) {
  VgnVolumes v;
  v.resolution = n;
  v.quality.assign(cube(n), 0.0f);
  v.rotation.assign(4 * cube(n), 0.0f);
  v.width.assign(cube(n), 0.0f);
  return v;
}

Eigen::Vector4f VgnVolumes::quaternion(std::size_t i) const {
  const std::size_t m = voxel_count();
  return Eigen::Vector4f(rotation[i], rotation[m + i], rotation[2 * m + i], rotation[3 * m + i]);
}

VgnVolumes vgn_process(const std::vector<float>& tsdf_grid, VgnVolumes volumes,
                       const VgnOptions& options) {
  const int n = volumes.resolution;
  const std::size_t m = cube(n);
  if (n <= 0 || volumes.quality.size() != m || volumes.width.size() != m ||
      volumes.rotation.size() != 4 * m || tsdf_grid.size() != m)
    throw InputError("vgn_process: volumes of " + std::to_string(n) + "^3 voxels expected; got " +
                     std::to_string(volumes.quality.size()) + " quality, " +
                     std::to_string(volumes.rotation.size()) + " rotation, " +
                     std::to_string(volumes.width.size()) + " width and " +
                     std::to_string(tsdf_grid.size()) + " TSDF values");
  std::vector<float>& q = volumes.quality;

  if (options.gaussian_sigma > 0.0) {
    const std::vector<double> w = gaussian_kernel(options.gaussian_sigma);
    for (int axis = 0; axis < 3; ++axis) smooth_axis(&q, n, axis, w);
  }

  // Band mask: binary_dilation(free, iterations=2, mask=!material) with the 6-connected cross and
  // zero border. Material voxels are never set, so the dilation cannot pass through them.
  std::vector<char> material(m), valid(m);
  for (std::size_t i = 0; i < m; ++i) {
    const float t = tsdf_grid[i];
    material[i] = 1e-3f < t && t < 0.5f;
    valid[i] = t > 0.5f;
  }
  const std::size_t sx = static_cast<std::size_t>(n) * n, sy = n;
  for (int iteration = 0; iteration < 2; ++iteration) {
    std::vector<char> next = valid;
    for (int x = 0; x < n; ++x)
      for (int y = 0; y < n; ++y)
        for (int z = 0; z < n; ++z) {
          const std::size_t i = x * sx + y * sy + z;
          if (valid[i] || material[i]) continue;
          next[i] = (x > 0 && valid[i - sx]) || (x + 1 < n && valid[i + sx]) ||
                    (y > 0 && valid[i - sy]) || (y + 1 < n && valid[i + sy]) ||
                    (z > 0 && valid[i - 1]) || (z + 1 < n && valid[i + 1]);
        }
    valid.swap(next);
  }
  // numpy compares a float32 array with a Python float in float32.
  const float min_w = static_cast<float>(options.min_width_voxels);
  const float max_w = static_cast<float>(options.max_width_voxels);
  for (std::size_t i = 0; i < m; ++i) {
    const float w = volumes.width[i];
    if (!valid[i] || w < min_w || w > max_w) q[i] = 0.0f;
  }
  return volumes;
}

std::vector<VgnVoxelGrasp> vgn_select(const VgnVolumes& processed, const VgnOptions& options) {
  const int n = processed.resolution;
  const std::size_t m = cube(n);
  if (n <= 0 || processed.quality.size() != m || processed.width.size() != m ||
      processed.rotation.size() != 4 * m)
    throw InputError("vgn_select: volumes of " + std::to_string(n) + "^3 voxels expected");
  const float threshold = static_cast<float>(options.quality_threshold);
  std::vector<float> q = processed.quality;
  for (float& v : q)
    if (v < threshold) v = 0.0f;

  // maximum_filter(size) is separable; scipy centres an even window at size / 2, so the window of
  // voxel i is [i - size/2, i - size/2 + size - 1]. Its "reflect" border only repeats voxels
  // already inside the clamped window, so clamping gives the same maximum.
  const int lo = -(options.nms_size / 2), hi = lo + options.nms_size - 1;
  std::vector<float> mx = q, tmp(m);
  const std::array<std::size_t, 3> strides{static_cast<std::size_t>(n) * n,
                                           static_cast<std::size_t>(n), 1};
  for (int axis = 0; axis < 3; ++axis) {
    const std::size_t s = strides[axis];
    for (std::size_t i = 0; i < m; ++i) {
      const int c = static_cast<int>((i / s) % n);
      const std::size_t base = i - c * s;
      float best = mx[i];
      for (int k = std::max(0, c + lo); k <= std::min(n - 1, c + hi); ++k)
        best = std::max(best, mx[base + k * s]);
      tmp[i] = best;
    }
    mx.swap(tmp);
  }

  std::vector<VgnVoxelGrasp> out;
  for (std::size_t i = 0; i < m; ++i) {
    if (q[i] == 0.0f || q[i] != mx[i]) continue;
    VgnVoxelGrasp g;
    g.index = VoxelIndex(static_cast<int>(i / strides[0]), static_cast<int>((i / n) % n),
                         static_cast<int>(i % n));
    g.quality = q[i];
    g.quaternion = processed.quaternion(i);
    g.width_voxels = processed.width[i];
    out.push_back(g);
  }
  return out;
}

Grasp vgn_to_grasp(const VgnVoxelGrasp& g, const GridSpec& grid, const VgnOptions& options) {
  const Eigen::Vector4d q = g.quaternion.cast<double>();
  if (!(q.norm() > 1e-12) || !q.allFinite())
    throw InputError("vgn_to_grasp: the predicted quaternion at voxel (" +
                     std::to_string(g.index.x()) + ", " + std::to_string(g.index.y()) + ", " +
                     std::to_string(g.index.z()) + ") is zero or not finite");
  const Eigen::Quaterniond rotation(q[3], q[0], q[1], q[2]);  // (x, y, z, w) as scipy
  Grasp out;
  out.pose = Pose::Identity();
  out.pose.linear() = rotation.normalized().toRotationMatrix();
  const Eigen::Vector3d p_vgn =
      grid.origin() + (g.index.cast<double>().array() + options.position_offset_voxels).matrix() *
                          grid.voxel_size();
  out.pose.translation() = p_vgn + options.frame_offset * out.pose.linear().col(2);
  out.width = static_cast<double>(g.width_voxels) * grid.voxel_size();
  out.quality = static_cast<double>(g.quality);
  return out;
}

namespace {

VgnOptions options_from_config(const GraspConfig& config) {
  if (config.vgn_model.empty())
    throw NotFoundError(
        "grasp.detector 'vgn' needs VGN's weights: set grasp.vgn_model to a file written by "
        "scripts/convert_vgn_weights.py (docs/GRASPING.md)");
  VgnOptions o;
  o.model_path = config.vgn_model;
  o.quality_threshold = config.quality_threshold;
  return o;
}

const VgnOptions& validated(const VgnOptions& options) {
  options.validate();
  return options;
}

}  // namespace

// Options are checked before the (slow) weight loading.
VgnDetector::VgnDetector(const VgnOptions& options)
    : options_(validated(options)), network_(options.model_path, options.num_threads) {}

VgnDetector::VgnDetector(const GraspConfig& config) : VgnDetector(options_from_config(config)) {}

std::vector<Grasp> VgnDetector::detect(const perception::TsdfVolume& tsdf) {
  const std::vector<float> grid = tsdf.vgn_grid();
  const VgnVolumes processed = vgn_process(grid, network_.forward(grid), options_);
  std::vector<Grasp> grasps;
  for (const VgnVoxelGrasp& g : vgn_select(processed, options_))
    grasps.push_back(vgn_to_grasp(g, tsdf.grid(), options_));
  sort_by_quality(&grasps);
  return grasps;
}

}  // namespace nbvgrasp::grasp
