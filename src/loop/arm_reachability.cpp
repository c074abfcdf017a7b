#include "nbvgrasp/loop/arm_reachability.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include "nbvgrasp/physics/grasp_executor.hpp"

namespace nbvgrasp::loop {

ArmGraspReachability::ArmGraspReachability(const robot::PandaModel& model,
                                           const ExecutionConfig& execution)
    : model_(model), execution_(execution) {
  for (int i = 1; i <= 7; ++i)
    link_radius_ =
        std::max(link_radius_, model.description().link_radius("link" + std::to_string(i)));
}

bool ArmGraspReachability::arm_clears_table(const robot::Joints& q) const {
  constexpr double kClearance = 0.005;
  const std::array<Pose, 8> frames = model_.link_poses(q);
  for (std::size_t i = 1; i < frames.size(); ++i)
    if (std::min(frames[i - 1].translation().z(), frames[i].translation().z()) <
        link_radius_ + kClearance)
      return false;
  return true;
}

std::vector<grasp::Grasp> ArmGraspReachability::operator()(
    const robot::Joints& q_now, const std::vector<grasp::Grasp>& valid) const {
  std::vector<grasp::Grasp> out;
  robot::IkOptions o;
  o.seed = 0;
  int checked = 0;
  for (const grasp::Grasp& g : valid) {
    if (checked++ >= kMaxChecks) break;
    for (double flip : {0.0, M_PI}) {
      const Pose G = g.pose * Eigen::AngleAxisd(flip, Eigen::Vector3d::UnitZ());
      const auto [A, P] = sim::grasp_approach_poses(G, execution_);
      const auto qa = model_.solve_ik(A, robot::Frame::kTcp, q_now, o);
      const auto qp = qa ? model_.solve_ik(P, robot::Frame::kTcp, *qa, o) : std::nullopt;
      const auto qg = qp ? model_.solve_ik(G, robot::Frame::kTcp, *qp, o) : std::nullopt;
      if (qg && arm_clears_table(*qp) && arm_clears_table(*qg)) {
        out.push_back(g);
        break;
      }
    }
  }
  return out;
}

}  // namespace nbvgrasp::loop
