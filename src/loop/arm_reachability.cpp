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
  for (int i = 1; i <= 7; ++i) {
    radius_of_link_[i] = model.description().link_radius("link" + std::to_string(i));
    link_radius_ = std::max(link_radius_, radius_of_link_[i]);
  }
}

bool ArmGraspReachability::arm_clears_map(const robot::Joints& q,
                                          const perception::TsdfVolume& map) const {
  // Probe points on two shells (the capsule radius plus margin, and half of it) around samples
  // 1 cm apart along each link segment.
  static const std::vector<Eigen::Vector3d> directions = [] {
    std::vector<Eigen::Vector3d> d;
    for (int x = -1; x <= 1; ++x)
      for (int y = -1; y <= 1; ++y)
        for (int z = -1; z <= 1; ++z)
          if (x || y || z) d.push_back(Eigen::Vector3d(x, y, z).normalized());
    return d;
  }();
  const GridSpec& grid = map.grid();
  auto occupied = [&](const Eigen::Vector3d& p) {
    const VoxelIndex v = grid.voxel_of(p);
    return map.observed(v) && map.value(v) < 0.0f;  // false outside the grid
  };
  const std::array<Pose, 8> frames = model_.link_poses(q);
  for (int link = 2; link <= 7; ++link) {
    const double r = radius_of_link_[link] + kMapMargin;
    const Eigen::Vector3d a = frames[link - 1].translation(), b = frames[link].translation();
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / 0.01)));
    for (int k = 0; k <= n; ++k) {
      const Eigen::Vector3d c = a + (b - a) * (static_cast<double>(k) / n);
      if (occupied(c)) return false;
      for (const Eigen::Vector3d& d : directions)
        if (occupied(c + r * d) || occupied(c + 0.5 * r * d)) return false;
    }
  }
  return true;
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
    const robot::Joints& q_now, const std::vector<grasp::Grasp>& valid,
    const perception::TsdfVolume* map) const {
  std::vector<grasp::Grasp> out;
  robot::IkOptions o;
  o.seed = 0;
  int checked = 0;
  // Per grasp the furthest stage either orientation reached: 0 IK, 1 table, 2 map.
  std::size_t dropped[3] = {0, 0, 0};
  std::size_t unchecked = 0;
  for (const grasp::Grasp& g : valid) {
    if (checked++ >= kMaxChecks) {
      ++unchecked;
      continue;
    }
    int furthest = 0;
    bool kept = false;
    for (const Pose& G : sim::executable_grasp_poses(g.pose, execution_)) {
      const auto [A, P] = sim::grasp_approach_poses(G, execution_);
      const auto qa = model_.solve_ik(A, robot::Frame::kTcp, q_now, o);
      const auto qp = qa ? model_.solve_ik(P, robot::Frame::kTcp, *qa, o) : std::nullopt;
      const auto qg = qp ? model_.solve_ik(G, robot::Frame::kTcp, *qp, o) : std::nullopt;
      if (!qg) continue;
      if (!(arm_clears_table(*qp) && arm_clears_table(*qg))) {
        furthest = std::max(furthest, 1);
        continue;
      }
      furthest = 2;
      bool clear = true;
      if (map) {
        // The descent from the transit end to the pregrasp (joint interpolation of the Cartesian
        // line), the pregrasp and the grasp.
        constexpr int kDescentSamples = 4;
        for (int k = 0; k <= kDescentSamples && clear; ++k)
          clear =
              arm_clears_map(*qa + (*qp - *qa) * (static_cast<double>(k) / kDescentSamples), *map);
        clear = clear && arm_clears_map(*qg, *map);
      }
      if (clear) {
        out.push_back(g);
        kept = true;
        break;
      }
    }
    if (!kept) ++dropped[furthest];
  }
  last_rejections_.clear();
  const char* names[3] = {"arm-ik", "arm-table", "arm-map"};
  for (int k = 0; k < 3; ++k)
    if (dropped[k] > 0) last_rejections_.emplace_back(names[k], dropped[k]);
  if (unchecked > 0) last_rejections_.emplace_back("arm-unchecked", unchecked);
  return out;
}

}  // namespace nbvgrasp::loop
