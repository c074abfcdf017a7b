#include "nbvgrasp/grasp/grasp_filter.hpp"

#include <cmath>
#include <string>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::grasp {

Aabb target_region(const GridSpec& grid, const VoxelBox& b_t) {
  if (b_t.empty()) return Aabb();
  return grid.box_bounds(b_t);
}

GraspFilter::GraspFilter(double quality_threshold) : tau_q_(quality_threshold) {
  if (!(quality_threshold >= 0.0 && quality_threshold <= 1.0))
    throw ConfigError("grasp.quality_threshold: " + std::to_string(quality_threshold) +
                      " is not in [0, 1]");
}

std::vector<Grasp> GraspFilter::filter(const std::vector<Grasp>& grasps, const Aabb& box) const {
  std::vector<Grasp> out;
  if (box.empty()) return out;
  for (const Grasp& g : grasps)
    if (g.quality > tau_q_ && box.contains(g.position())) out.push_back(g);
  sort_by_quality(&out);
  return out;
}

std::optional<Grasp> GraspFilter::best(const std::vector<Grasp>& grasps, const Aabb& box) const {
  std::optional<Grasp> best;
  if (box.empty()) return best;
  for (const Grasp& g : grasps)
    if (g.quality > tau_q_ && box.contains(g.position()) && (!best || g.quality > best->quality))
      best = g;
  return best;
}

StabilityWindow::StabilityWindow(int window, double radius_m, bool consecutive)
    : window_(window), radius_(radius_m), consecutive_(consecutive) {
  if (window < 1)
    throw ConfigError("grasp.stability_window: " + std::to_string(window) + " must be at least 1");
  if (!(std::isfinite(radius_m) && radius_m >= 0.0))
    throw ConfigError("grasp.stability_radius_voxels: radius " + std::to_string(radius_m) +
                      " m must be finite and >= 0");
}

StabilityWindow::StabilityWindow(const GraspConfig& config, double voxel_size)
    : StabilityWindow(config.stability_window, config.stability_radius_voxels * voxel_size,
                      config.stability_consecutive) {}

void StabilityWindow::reset() {
  views_ = 0;
  support_ = 0;
  candidate_.reset();
  history_.clear();
}

bool StabilityWindow::update(const std::vector<Grasp>& valid_grasps) {
  ++views_;
  std::vector<Eigen::Vector3d> positions;
  positions.reserve(valid_grasps.size());
  candidate_.reset();
  for (const Grasp& g : valid_grasps) {
    positions.push_back(g.position());
    if (!candidate_ || g.quality > candidate_->quality) candidate_ = g;
  }
  history_.push_back(std::move(positions));
  // Consecutive counting never looks further back than T views.
  if (consecutive_)
    while (static_cast<int>(history_.size()) > window_) history_.pop_front();

  support_ = 0;
  if (!candidate_) return false;
  const Eigen::Vector3d c = candidate_->position();
  const double r2 = radius_ * radius_;
  for (auto it = history_.rbegin(); it != history_.rend(); ++it) {
    bool supports = false;
    for (const Eigen::Vector3d& p : *it)
      if ((p - c).squaredNorm() <= r2) {
        supports = true;
        break;
      }
    if (supports)
      ++support_;
    else if (consecutive_)
      break;
  }
  return ready();
}

}  // namespace nbvgrasp::grasp
