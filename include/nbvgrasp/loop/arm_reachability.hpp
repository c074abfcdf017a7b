#pragma once

#include <array>
#include <string>
#include <utility>
#include <vector>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/grasp/grasp.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"
#include "nbvgrasp/robot/panda_model.hpp"

namespace nbvgrasp::loop {

/// Which eq. 6-valid grasps the arm can execute from joint configuration `q`, as GraspExecutor will
/// try them: IK of the transit end above the pregrasp, the pregrasp and the grasp (as posed; also
/// turned by pi about the approach with execution.try_turned_grasp), and every arm segment at the
/// pregrasp and grasp configurations, thickened by the largest link radius, at least 5 mm above the
/// table (the grasp detector models the hand only; a low side grasp puts the wrist into the table).
/// With the map, the arm's link capsules (links 2-7) at the pregrasp, at the grasp and along the
/// descent from the transit height must also keep `map_margin` away from observed occupied space:
/// the executor's descent and approach hit neighbours with the elbow and wrist, which no hand check
/// sees. At most kMaxChecks grasps are tried, best first. The simulated trial and the replay of its
/// recording use the same check, so that both keep the same grasps.
class ArmGraspReachability {
 public:
  static constexpr int kMaxChecks = 16;

  /// `model` is the planner's (believed) arm; it must outlive this object.
  ArmGraspReachability(const robot::PandaModel& model, const ExecutionConfig& execution);

  static constexpr double kMapMargin = 0.01;

  /// The reachable grasps of `valid` (best first), from configuration `q`; `map` (may be null) is
  /// the planner's TSDF.
  std::vector<grasp::Grasp> operator()(const robot::Joints& q,
                                       const std::vector<grasp::Grasp>& valid,
                                       const perception::TsdfVolume* map = nullptr) const;
  bool arm_clears_table(const robot::Joints& q) const;
  /// Why the last call dropped grasps, (reason, count) with nonzero counts: `arm-ik` (no IK for
  /// the transit end, pregrasp or grasp), `arm-table` (an arm segment near the table), `arm-map`
  /// (a link capsule in observed occupied space), `arm-unchecked` (beyond kMaxChecks).
  const std::vector<std::pair<std::string, std::size_t>>& last_rejections() const {
    return last_rejections_;
  }
  /// No link capsule (2-7) within its radius + kMapMargin of an observed occupied voxel.
  bool arm_clears_map(const robot::Joints& q, const perception::TsdfVolume& map) const;

 private:
  const robot::PandaModel& model_;
  ExecutionConfig execution_;
  double link_radius_ = 0.0;
  std::array<double, 8> radius_of_link_{};  ///< index = link number
  mutable std::vector<std::pair<std::string, std::size_t>> last_rejections_;
};

}  // namespace nbvgrasp::loop
