#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/voxel_grid.hpp"
#include "nbvgrasp/grasp/grasp.hpp"
#include "nbvgrasp/grasp/grasp_detector.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"

namespace nbvgrasp::grasp {

/// Parameters of the `vgn` detector. Defaults are those of VGN's detection.py (`process`, `select`)
/// and of its real-robot grasp frame; docs/GRASPING.md ("VGN") explains each and where we differ.
struct VgnOptions {
  /// Weights converted by scripts/convert_vgn_weights.py (grasp.vgn_model).
  std::string model_path;

  double gaussian_sigma = 1.0;     ///< smoothing of the quality volume (voxels); 0 = none
  double min_width_voxels = 1.33;  ///< voxels whose predicted width is below this are dropped
  double max_width_voxels = 9.33;  ///< ... or above this (VGN: 1 cm and 7 cm at 7.5 mm voxels)
  double quality_threshold = 0.9;  ///< VGN's select(); the registry uses grasp.quality_threshold
  int nms_size = 4;                ///< edge of the maximum-filter cube (voxels), as scipy's size
  /// Where in voxel i the grasp is placed: VGN places it at i * voxel_size from the grid origin
  /// (0: its training labels are round(p / voxel)); 0.5 would be our voxel centre.
  double position_offset_voxels = 0.0;
  /// VGN's grasp frame origin lies this far behind ours along the approach: 0.065 m from the
  /// Panda flange (vgn config/panda.yaml T_tool0_tcp, active_grasp ee_grasp_offset) against the
  /// Franka TCP at 0.1034 m (HandModel). Same axes: z approach, y closing.
  double frame_offset = 0.1034 - 0.065;
  /// LibTorch intra-op threads, set process-wide when the network loads; 0 leaves LibTorch's
  /// default (one per core). 1 by default: trial workers run in parallel processes, and one thread
  /// keeps the sums, hence the grasps, the same on every machine.
  int num_threads = 1;

  /// Throws ConfigError naming the field for a value out of range (model_path is checked on load).
  void validate() const;
};

/// VGN's three per-voxel output volumes, C order [x][y][z] like TsdfVolume::vgn_grid().
struct VgnVolumes {
  int resolution = 0;
  std::vector<float> quality;   ///< n^3, in [0, 1]
  std::vector<float> rotation;  ///< 4 n^3, channel-major [c][x][y][z]: quaternion (x, y, z, w)
  std::vector<float> width;     ///< n^3, in voxels

  /// Volumes of n^3 voxels filled with zeros.
  static VgnVolumes zeros(int n);
  std::size_t voxel_count() const { return quality.size(); }
  /// Quaternion (x, y, z, w) of the voxel with linear index i.
  Eigen::Vector4f quaternion(std::size_t i) const;
};

/// One grasp as VGN's select() returns it, in voxel units.
struct VgnVoxelGrasp {
  VoxelIndex index = VoxelIndex::Zero();
  float quality = 0.0f;
  Eigen::Vector4f quaternion = Eigen::Vector4f(0, 0, 0, 1);  ///< (x, y, z, w), as predicted
  float width_voxels = 0.0f;
};

/// VGN's process(): smooths the quality (Gaussian, sigma, scipy's "nearest" border), zeroes it
/// outside the band of at most two 6-connected steps from observed free space that does not cross
/// observed material (tsdf_grid > 0.5 free, 1e-3 < tsdf_grid < 0.5 material; tsdf_grid is
/// vgn_grid()), and where the width is outside [min_width_voxels, max_width_voxels]. Throws
/// InputError when the volume sizes disagree.
VgnVolumes vgn_process(const std::vector<float>& tsdf_grid, VgnVolumes volumes,
                       const VgnOptions& options);

/// VGN's select(): drops qualities below quality_threshold, keeps the voxels equal to the maximum
/// of their nms_size^3 neighbourhood (scipy's maximum_filter window, offsets -size/2 up to
/// size - size/2 - 1), in C order of the voxel index.
std::vector<VgnVoxelGrasp> vgn_select(const VgnVolumes& processed, const VgnOptions& options);

/// A voxel grasp as our Grasp: position grid origin + (index + position_offset_voxels) * voxel,
/// moved frame_offset along the approach (VGN's frame origin to our TCP); width in metres.
Grasp vgn_to_grasp(const VgnVoxelGrasp& voxel_grasp, const GridSpec& grid,
                   const VgnOptions& options);

/// True when nbvgrasp was built with LibTorch (NBVGRASP_WITH_TORCH), so VgnNetwork can load.
bool vgn_available();

/// VGN's ConvNet (vgn networks.py: encoder conv1-3, decoder conv1-3, conv_qual, conv_rot,
/// conv_width) evaluated with LibTorch on the CPU. Not thread-safe: one forward() at a time.
class VgnNetwork {
 public:
  /// Loads weights written by scripts/convert_vgn_weights.py. Throws NotFoundError for a missing
  /// file (or a build without LibTorch) and InputError naming the file and the tensor for an
  /// unreadable file or a tensor that is missing, extra or of the wrong shape.
  explicit VgnNetwork(const std::string& path, int num_threads = 0);
  ~VgnNetwork();
  VgnNetwork(VgnNetwork&&) noexcept;
  VgnNetwork& operator=(VgnNetwork&&) noexcept;

  /// Forward pass on a cubic grid (n^3, C order; n >= 8, VGN's weights were trained on 40^3):
  /// sigmoid quality, unit quaternion, width. Throws InputError for a grid that is not a cube.
  VgnVolumes forward(const std::vector<float>& grid) const;

  /// Number of weights loaded (313k for VGN's ConvNet).
  std::size_t parameter_count() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// VGN as a GraspDetector (registered as `vgn` when built with LibTorch): network, process(),
/// select(), our grasp frame, sorted by quality. See docs/GRASPING.md.
class VgnDetector : public GraspDetector {
 public:
  /// Loads options.model_path; throws as VgnNetwork, ConfigError for invalid options.
  explicit VgnDetector(const VgnOptions& options);
  /// VGN's defaults with grasp.vgn_model and quality_threshold = grasp.quality_threshold (tau_q,
  /// so that the grasp filter, not the detector, decides). Throws NotFoundError when no model is
  /// configured.
  explicit VgnDetector(const GraspConfig& config);

  std::vector<Grasp> detect(const perception::TsdfVolume& tsdf) override;
  std::string name() const override { return "vgn"; }
  const VgnOptions& options() const { return options_; }

 private:
  VgnOptions options_;
  VgnNetwork network_;
};

}  // namespace nbvgrasp::grasp
