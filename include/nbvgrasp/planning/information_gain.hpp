#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <vector>

#include "nbvgrasp/core/camera.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/voxel_grid.hpp"
#include "nbvgrasp/planning/voxel_ray_caster.hpp"

namespace nbvgrasp {
struct Config;
}
namespace nbvgrasp::perception {
class TsdfVolume;
}

namespace nbvgrasp::planning {

class RayArena;

struct InformationGainOptions {
  int ray_stride_px = 0;           ///< 0 = about one ray per voxel at working_distance
  double working_distance = 0.45;  ///< R_s, for the automatic stride
  bool count_unobserved = false;   ///< also count unobserved voxels (off: paper, active_grasp)
  /// Memory for remembered ray traversals (see InformationGain), at most 4 GiB; 0 turns the cache
  /// off.
  std::size_t ray_cache_bytes = std::size_t{256} << 20;

  /// planner.ray_stride_px, planner.hemisphere_radius, planner.count_unobserved.
  static InformationGainOptions from_config(const Config& config);
};

/// The informative part of R(xi) for one view: the voxels its rays reach before the stop rule ends
/// them that can carry gain (observed rear-side voxels, plus unobserved voxels when
/// count_unobserved), each once, in the order first reached. Free-space voxels of R(xi) never
/// count, so they are not recorded. This is the sensor-model half of the split of
/// mav_active_3d_planning: any number of gains (whole workspace, any box, any alpha) can be scored
/// from one cast.
struct VisibleSet {
  std::vector<std::uint32_t> voxels;  ///< linear indices (GridSpec::linear)
  std::int64_t voxel_steps = 0;       ///< voxels traversed by all rays (with repeats)
  int rays = 0;  ///< rays traced: those inside the image rectangle bounding W's projection
};

/// Gains of one view (eq. 2-4).
struct ViewGain {
  std::int64_t counted = 0;         ///< sum over R(xi) of the indicator (rear side [or unobserved])
  std::int64_t counted_in_box = 0;  ///< the same restricted to the box
  double geometric = 0.0;           ///< G_g = counted / |W|
  double semantic = 0.0;            ///< G_s = counted_in_box / |B|, 0 for an empty box
  double combined = 0.0;            ///< G = (1 - alpha) G_g + alpha G_s; G_g when the box is empty
};

/// All candidates of one decision.
struct GainResult {
  std::vector<ViewGain> gains;  ///< per candidate, in the order given
  int best = -1;                ///< argmax of `combined` (eq. 5), lowest index on ties; -1 if none
  std::int64_t voxel_steps = 0;
  std::int64_t rays = 0;
};

/// Rear-side information gain of candidate views on a TSDF map (paper section 2.2, DESIGN section
/// 4).
///
/// Sensor model: rays from the camera centre through the subsampled pixel grid, exact voxel
/// traversal clipped to W. Every voxel a ray reaches joins R(xi) (once per view, a bitset), until
/// the ray crosses an observed front surface: it stops at the first voxel v_k with
/// observed(v_k), tsdf(v_k) < 0, observed(v_{k-1}) and tsdf(v_{k-1}) >= 0 (approaching a surface
/// that some earlier view has seen from this side); v_k and everything behind it stay out of R(xi).
/// It also ends where it leaves the grid. Rear-side voxels reached from behind (from unobserved
/// space, or from inside the negative band) are in R(xi): this view would see them.
///
/// Evaluator: counted = |{v in R(xi): observed(v) and tsdf(v) < 0}| (plus unobserved voxels when
/// count_unobserved), G_g = counted / |W| (|W| = all grid voxels), G_s = counted inside the box /
/// |box| (0 when the box is empty), G = (1 - alpha) G_g + alpha G_s, or G = G_g when the box is
/// empty (the paper: with no detection the combined gain reduces to the geometric one).
///
/// Ray cache: the voxels a ray passes through depend only on the camera pose and the grid, not on
/// the map, and a trial scores the same candidate poses at every decision. The first visible_set()
/// of a pose keeps the linear indices of the voxels each ray visits; later calls for a
/// bit-identical pose walk those lists instead of stepping the traversal again (a ray that now
/// passes where it stopped before is traversed on from there, once). Results are the same with and
/// without the cache. Poses are remembered until `ray_cache_bytes` is used up; later new poses are
/// cast directly.
///
/// Not thread safe (scratch buffers); use one instance per thread.
class InformationGain {
 public:
  InformationGain(const GridSpec& grid, const PinholeIntrinsics& K,
                  InformationGainOptions options = InformationGainOptions());
  ~InformationGain();
  InformationGain(InformationGain&&) noexcept;
  InformationGain& operator=(InformationGain&&) noexcept;

  const VoxelRayCaster& caster() const { return caster_; }
  const InformationGainOptions& options() const { return options_; }

  /// Prepares the per-voxel states of `tsdf` (whose grid must equal this one's; InputError
  /// otherwise). visible_set() and evaluate() then use them until the next call.
  void set_map(const perception::TsdfVolume& tsdf);

  /// Sensor model on the current map.
  VisibleSet visible_set(const Pose& T_world_camera);
  /// Evaluator on the current map.
  ViewGain evaluate(const VisibleSet& visible, const VoxelBox& box, double alpha) const;

  /// Poses in the ray cache and the bytes they take.
  std::size_t cached_views() const { return cache_.size(); }
  std::size_t cached_bytes() const;
  /// Forgets the remembered traversals.
  void clear_ray_cache();

  /// set_map, then visible_set + evaluate for each view, and the argmax.
  GainResult evaluate_views(const perception::TsdfVolume& tsdf, const std::vector<Pose>& views,
                            const VoxelBox& box, double alpha);

 private:
  // Per-voxel state, one bit each: observed with tsdf >= 0, observed with tsdf < 0, unobserved.
  enum : std::uint8_t { kPositive = 1, kNegative = 2, kUnobserved = 4 };

  GridSpec grid_;
  PinholeIntrinsics K_;
  InformationGainOptions options_;
  VoxelRayCaster caster_;
  // One traced ray of a remembered pose: the voxels the sensor model visited on it, as linear
  // indices (16 bits when the grid has at most 2^16 voxels, 32 otherwise) at [begin, end) of the
  // arena seen as an index array. A ray the stop rule ended is kept as that prefix; if a later map
  // lets it pass, it is traversed again and kept to the grid exit (`complete`).
  struct CachedRay {
    std::uint32_t begin = 0, end = 0;
    std::uint32_t ray = 0;  // index into caster_.camera_rays()
    std::uint32_t complete = 0;
  };
  struct CachedPose {
    std::size_t rays_offset = 0;  // bytes from the arena's base to its CachedRay array
    std::uint32_t count = 0;
  };
  using PoseKey = std::array<double, 12>;
  template <class Index>
  void walk(const Pose& T_world_camera, std::uint8_t informative, const CachedPose& pose,
            VisibleSet* out);
  // Casts every ray of the pose; with `record`, also writes their lists into the arena and returns
  // the pose's entry for the cache.
  template <class Index>
  std::optional<CachedPose> cast(const Pose& T_world_camera, std::uint8_t informative, bool record,
                                 VisibleSet* out);

  std::vector<std::uint8_t> state_;
  std::vector<std::uint64_t> seen_;  // bitset over voxels, cleared per view
  std::size_t reserve_ = 4096;       // capacity hint for the next visible set
  bool has_map_ = false;
  std::unique_ptr<RayArena> arena_;  // made at the first pose remembered
  std::map<PoseKey, CachedPose> cache_;
  std::vector<CachedRay> scratch_rays_;  // a pose's rays while it is cast, reused
};

/// Argmax with the lowest index on ties; -1 for an empty list.
int argmax_combined(const std::vector<ViewGain>& gains);

}  // namespace nbvgrasp::planning
