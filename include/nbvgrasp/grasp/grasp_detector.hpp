#pragma once

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/grasp/grasp.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"

namespace nbvgrasp::grasp {

/// Grasp detector (paper section 2.3; VGN in the paper): the TSDF map in, candidate grasps out,
/// sorted by quality (best first), one per neighbourhood (non-maximum suppression). The map is the
/// only input, so a network with VGN's architecture (40^3 TSDF in; quality, rotation, width out)
/// can replace the analytic default without changing any caller.
///
/// Thread safety: one instance must not run detect() concurrently; separate instances are
/// independent.
class GraspDetector {
 public:
  virtual ~GraspDetector() = default;
  virtual std::vector<Grasp> detect(const perception::TsdfVolume& tsdf) = 0;
  /// The grasps whose position lies in `region` (world), for a caller that uses no others (the
  /// loop: the target's box B_t). The default is detect() on the whole map filtered to the
  /// region. A detector may instead work only near the region (`learned` does): then a grasp is
  /// suppressed only by neighbours within one suppression radius of the region, not by one further
  /// out. An empty region gives no grasps.
  virtual std::vector<Grasp> detect_in(const perception::TsdfVolume& tsdf, const Aabb& region);
  virtual std::string name() const = 0;
  /// Why the last detect() dropped what it dropped, as (reason, count) pairs with nonzero counts,
  /// for trial records; empty when the detector keeps no such statistics.
  virtual std::vector<std::pair<std::string, std::size_t>> diagnostics() const { return {}; }

 protected:
  /// `grasps` less those whose position lies outside `region` (order kept).
  static std::vector<Grasp> keep_in_region(std::vector<Grasp> grasps, const Aabb& region);
};

using GraspDetectorFactory =
    std::function<std::unique_ptr<GraspDetector>(const GraspConfig& config)>;

/// Registers the built-in detectors (`antipodal`; `vgn` when built with LibTorch). Idempotent;
/// call before make_grasp_detector().
void register_builtin_grasp_detectors();
/// Adds (or replaces) a detector factory under `name`. Throws InputError for an empty name or
/// factory.
void register_grasp_detector(const std::string& name, GraspDetectorFactory factory);
/// Creates a registered detector. Unknown names throw NotFoundError listing the registered ones.
std::unique_ptr<GraspDetector> make_grasp_detector(const std::string& name,
                                                   const GraspConfig& config);
/// Registered names, sorted.
std::vector<std::string> grasp_detector_names();

}  // namespace nbvgrasp::grasp
