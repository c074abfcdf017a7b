#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/voxel_grid.hpp"
#include "nbvgrasp/perception/detector.hpp"
#include "nbvgrasp/perception/observation.hpp"

namespace nbvgrasp::perception {

/// Semantic voxel map aligned with the TSDF grid (paper section 2.1.1-2.1.2): per voxel a class
/// label (0 = unlabelled, else a 1-based id into classes()) and a confidence. The labelled set S_t
/// only grows; B_t (bounding_box()) is the smallest voxel box containing S_t and is kept up to date
/// incrementally.
class SemanticGrid {
 public:
  /// `max_depth`: depth samples beyond it (m) are ignored, as in the TSDF.
  explicit SemanticGrid(const GridSpec& grid, double max_depth = 2.0);

  const GridSpec& grid() const { return grid_; }

  /// Eq. 1: for every detection with confidence >= tau_p, every mask pixel with valid depth is
  /// back-projected (intrinsics, depth, T_world_camera) to a world point; the voxel it falls in
  /// (ignored when outside the grid) takes the detection's label and confidence iff confidence >=
  /// stored. Throws InputError when a mask's size differs from the depth image's or the pose is
  /// invalid.
  void integrate(const Observation& observation, const std::vector<Detection>& detections,
                 double tau_p);

  /// Class id (0 = unlabelled; outside the grid reads as 0).
  int label(const VoxelIndex& v) const { return grid_.in_bounds(v) ? labels_[grid_.linear(v)] : 0; }
  float confidence(const VoxelIndex& v) const {
    return grid_.in_bounds(v) ? confidences_[grid_.linear(v)] : 0.0f;
  }
  const std::vector<std::int32_t>& labels() const { return labels_; }
  const std::vector<float>& confidences() const { return confidences_; }

  /// B_t over all labelled voxels; empty VoxelBox when S_t is empty. O(1).
  VoxelBox bounding_box() const { return box_; }
  /// Box of the voxels currently labelled `class_name` (empty for an unknown class).
  VoxelBox bounding_box(const std::string& class_name) const;
  /// |S_t|.
  std::size_t labelled_count() const { return labelled_; }
  /// Number of voxels currently labelled `class_name`.
  std::size_t labelled_count(const std::string& class_name) const;
  /// p inside the world box of B_t (closed); false when B_t is empty.
  bool contains(const Eigen::Vector3d& p_world) const;

  /// Id of a class name, registering it (1-based ids in order of first use).
  int label_of(const std::string& class_name);
  /// Id of a class name, 0 when it was never registered.
  int find_label(const std::string& class_name) const;
  /// Registered class names; classes()[id - 1] is the name of id.
  const std::vector<std::string>& classes() const { return classes_; }

  /// Labelled voxel centres as a binary PLY point cloud, coloured by class.
  void write_ply(const std::string& path) const;
  /// <prefix>_labels.npy (int32) and <prefix>_confidence.npy (float32), shape (n, n, n), C order.
  void write_npy(const std::string& prefix) const;

  /// Clears labels, confidences, B_t (the class registry is kept).
  void reset();

 private:
  void set_voxel(std::size_t index, int label, float confidence);
  void refresh_class_box(int label) const;

  GridSpec grid_;
  double max_depth_;
  std::vector<std::int32_t> labels_;
  std::vector<float> confidences_;
  std::vector<std::string> classes_;
  VoxelBox box_;
  std::size_t labelled_ = 0;
  // Per class id: voxel count, box (grown incrementally) and whether a voxel left the class since
  // the box was last computed (then the box is recomputed by a scan on demand).
  std::vector<std::size_t> class_counts_;
  mutable std::vector<VoxelBox> class_boxes_;
  mutable std::vector<char> class_box_stale_;
};

}  // namespace nbvgrasp::perception
