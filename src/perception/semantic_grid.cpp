#include "nbvgrasp/perception/semantic_grid.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/mesh_io.hpp"
#include "nbvgrasp/core/npy.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"

namespace nbvgrasp::perception {

SemanticGrid::SemanticGrid(const GridSpec& grid, double max_depth)
    : grid_(grid), max_depth_(max_depth) {
  if (!(max_depth > 0.0)) throw InputError("semantic grid: max_depth must be positive");
  reset();
}

void SemanticGrid::reset() {
  labels_.assign(grid_.voxel_count(), 0);
  confidences_.assign(grid_.voxel_count(), 0.0f);
  box_ = VoxelBox();
  labelled_ = 0;
  class_counts_.assign(classes_.size() + 1, 0);
  class_boxes_.assign(classes_.size() + 1, VoxelBox());
  class_box_stale_.assign(classes_.size() + 1, 0);
}

int SemanticGrid::label_of(const std::string& class_name) {
  const int found = find_label(class_name);
  if (found > 0) return found;
  classes_.push_back(class_name);
  class_counts_.push_back(0);
  class_boxes_.emplace_back();
  class_box_stale_.push_back(0);
  return static_cast<int>(classes_.size());
}

int SemanticGrid::find_label(const std::string& class_name) const {
  for (std::size_t i = 0; i < classes_.size(); ++i)
    if (classes_[i] == class_name) return static_cast<int>(i) + 1;
  return 0;
}

void SemanticGrid::set_voxel(std::size_t index, int label, float confidence) {
  const int old = labels_[index];
  confidences_[index] = confidence;
  if (old == label) return;
  labels_[index] = label;
  const VoxelIndex v = grid_.unlinear(index);
  if (old == 0) {
    ++labelled_;
    box_.extend(v);
  } else {
    --class_counts_[old];
    class_box_stale_[old] = 1;
  }
  ++class_counts_[label];
  class_boxes_[label].extend(v);
}

void SemanticGrid::integrate(const Observation& obs, const std::vector<Detection>& detections,
                             double tau_p) {
  const DepthImage& depth = obs.depth;
  const PinholeIntrinsics& K = obs.intrinsics;
  bool any = false;
  for (const Detection& d : detections) any = any || d.confidence >= tau_p;
  if (!any) return;
  K.validate();
  if (depth.width != K.width || depth.height != K.height ||
      depth.data.size() != static_cast<std::size_t>(K.width) * K.height)
    throw InputError("semantic integrate: depth image is " + std::to_string(depth.width) + "x" +
                     std::to_string(depth.height) + " but the intrinsics are " +
                     std::to_string(K.width) + "x" + std::to_string(K.height));
  if (!is_valid_pose(obs.T_world_camera, 1e-4))
    throw InputError("semantic integrate: T_world_camera is not a finite rigid transform");

  // Grid coordinates of the back-projected point: g = o + z * (a_u * cu + b_v * cv + c), with the
  // per-column and per-row terms precomputed.
  const double h = grid_.voxel_size();
  const Eigen::Matrix3d R = obs.T_world_camera.linear() / h;
  const Eigen::Vector3d o = (obs.T_world_camera.translation() - grid_.origin()) / h;
  const int width = K.width;
  const int height = K.height;
  std::vector<Eigen::Vector3d> col_term(width), row_term(height);
  for (int u = 0; u < width; ++u) col_term[u] = R.col(0) * ((u - K.cx) / K.fx);
  for (int v = 0; v < height; ++v) row_term[v] = R.col(1) * ((v - K.cy) / K.fy) + R.col(2);
  const double n = grid_.resolution();
  const float max_d = static_cast<float>(max_depth_);

  for (const Detection& det : detections) {
    if (!(det.confidence >= tau_p)) continue;
    if (!(det.confidence >= 0.0 && det.confidence <= 1.0))
      throw InputError("semantic integrate: detection '" + det.class_name + "' has confidence " +
                       std::to_string(det.confidence) + ", expected a value in [0, 1]");
    if (det.mask.width != width || det.mask.height != height ||
        det.mask.data.size() != depth.data.size())
      throw InputError("semantic integrate: mask of detection '" + det.class_name + "' is " +
                       std::to_string(det.mask.width) + "x" + std::to_string(det.mask.height) +
                       ", expected " + std::to_string(width) + "x" + std::to_string(height));
    const int label = label_of(det.class_name);
    const float conf = static_cast<float>(det.confidence);
    const std::uint8_t* m = det.mask.data.data();
    const std::size_t total = det.mask.data.size();
    std::size_t p = 0;
    while (p < total) {
      // Skip empty mask runs eight bytes at a time.
      if (p + 8 <= total) {
        std::uint64_t word;
        std::memcpy(&word, m + p, 8);
        if (word == 0) {
          p += 8;
          continue;
        }
      }
      const std::size_t end = std::min(total, p + 8);
      for (; p < end; ++p) {
        if (!m[p]) continue;
        const float z = depth.data[p];
        if (!(z > 0.0f && z <= max_d)) continue;
        const int v = static_cast<int>(p / width);
        const int u = static_cast<int>(p - static_cast<std::size_t>(v) * width);
        const Eigen::Vector3d g = o + static_cast<double>(z) * (col_term[u] + row_term[v]);
        if (!(g.x() >= 0.0 && g.y() >= 0.0 && g.z() >= 0.0 && g.x() < n && g.y() < n && g.z() < n))
          continue;
        const std::size_t idx = grid_.linear(
            VoxelIndex(static_cast<int>(g.x()), static_cast<int>(g.y()), static_cast<int>(g.z())));
        if (conf >= confidences_[idx]) set_voxel(idx, label, conf);  // eq. 1; p = max
      }
    }
  }
}

void SemanticGrid::refresh_class_box(int label) const {
  if (!class_box_stale_[label]) return;
  VoxelBox b;
  for (std::size_t i = 0; i < labels_.size(); ++i)
    if (labels_[i] == label) b.extend(grid_.unlinear(i));
  class_boxes_[label] = b;
  class_box_stale_[label] = 0;
}

VoxelBox SemanticGrid::bounding_box(const std::string& class_name) const {
  const int label = find_label(class_name);
  if (label == 0) return VoxelBox();
  refresh_class_box(label);
  return class_boxes_[label];
}

std::size_t SemanticGrid::labelled_count(const std::string& class_name) const {
  const int label = find_label(class_name);
  return label == 0 ? 0 : class_counts_[label];
}

bool SemanticGrid::contains(const Eigen::Vector3d& p_world) const {
  if (box_.empty()) return false;
  return grid_.box_bounds(box_).contains(p_world);
}

void SemanticGrid::write_ply(const std::string& path) const {
  // A fixed, distinct palette per class id; brightness scaled by confidence.
  static const std::uint8_t kPalette[8][3] = {{230, 25, 75},  {60, 180, 75},  {0, 130, 200},
                                              {245, 130, 48}, {145, 30, 180}, {70, 240, 240},
                                              {240, 50, 230}, {210, 245, 60}};
  std::vector<Eigen::Vector3d> pts;
  std::vector<Eigen::Matrix<std::uint8_t, 3, 1>> colors;
  for (std::size_t i = 0; i < labels_.size(); ++i) {
    if (labels_[i] == 0) continue;
    pts.push_back(grid_.voxel_center(grid_.unlinear(i)));
    const auto& c = kPalette[(labels_[i] - 1) % 8];
    const float s = 0.3f + 0.7f * std::clamp(confidences_[i], 0.0f, 1.0f);
    colors.emplace_back(static_cast<std::uint8_t>(c[0] * s), static_cast<std::uint8_t>(c[1] * s),
                        static_cast<std::uint8_t>(c[2] * s));
  }
  write_point_cloud_ply(path, pts, colors);
}

void SemanticGrid::write_npy(const std::string& prefix) const {
  const std::size_t n = static_cast<std::size_t>(grid_.resolution());
  nbvgrasp::write_npy(prefix + "_labels.npy", labels_, {n, n, n});
  nbvgrasp::write_npy(prefix + "_confidence.npy", confidences_, {n, n, n});
}

}  // namespace nbvgrasp::perception
