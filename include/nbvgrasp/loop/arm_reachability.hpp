#pragma once

#include <vector>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/grasp/grasp.hpp"
#include "nbvgrasp/robot/panda_model.hpp"

namespace nbvgrasp::loop {

/// Which eq. 6-valid grasps the arm can execute from joint configuration `q`, as GraspExecutor will
/// try them: IK of the transit end above the pregrasp, the pregrasp and the grasp (either of the
/// hand's two symmetric orientations), and every arm segment at the pregrasp and grasp
/// configurations, thickened by the largest link radius, at least 5 mm above the table (the grasp
/// detector models the hand only; a low side grasp puts the wrist into the table). At most
/// kMaxChecks grasps are tried, best first. The simulated trial and the replay of its recording use
/// the same check, so that both keep the same grasps.
class ArmGraspReachability {
 public:
  static constexpr int kMaxChecks = 16;

  /// `model` is the planner's (believed) arm; it must outlive this object.
  ArmGraspReachability(const robot::PandaModel& model, const ExecutionConfig& execution);

  /// The reachable grasps of `valid` (best first), from configuration `q`.
  std::vector<grasp::Grasp> operator()(const robot::Joints& q,
                                       const std::vector<grasp::Grasp>& valid) const;
  bool arm_clears_table(const robot::Joints& q) const;

 private:
  const robot::PandaModel& model_;
  ExecutionConfig execution_;
  double link_radius_ = 0.0;
};

}  // namespace nbvgrasp::loop
