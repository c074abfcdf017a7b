#include "nbvgrasp/grasp/grasp_filter.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::grasp {

Aabb target_region(const GridSpec& grid, const VoxelBox& b_t) {
  if (b_t.empty()) return Aabb();
  return grid.box_bounds(b_t);
}

bool touches_label(const Grasp& grasp, const perception::SemanticGrid& semantics, int label,
                   int radius_voxels) {
  if (label <= 0 || radius_voxels < 0) return false;
  const GridSpec& grid = semantics.grid();
  for (const Eigen::Vector3d& contact : grasp.contacts()) {
    const VoxelIndex c = grid.voxel_of(contact);
    for (int dz = -radius_voxels; dz <= radius_voxels; ++dz)
      for (int dy = -radius_voxels; dy <= radius_voxels; ++dy)
        for (int dx = -radius_voxels; dx <= radius_voxels; ++dx)
          if (semantics.label(c + VoxelIndex(dx, dy, dz)) == label) return true;
  }
  return false;
}

std::vector<Grasp> keep_touching_label(const std::vector<Grasp>& grasps,
                                       const perception::SemanticGrid& semantics, int label,
                                       int radius_voxels) {
  std::vector<Grasp> out;
  for (const Grasp& g : grasps)
    if (touches_label(g, semantics, label, radius_voxels)) out.push_back(g);
  return out;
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

StabilityWindow::Rule parse_stability_rule(const std::string& name) {
  if (name == "position") return StabilityWindow::Rule::kPosition;
  if (name == "quality") return StabilityWindow::Rule::kQuality;
  throw ConfigError("grasp.stability_rule: '" + name + "', expected position or quality");
}

const char* to_string(StabilityWindow::Rule rule) {
  return rule == StabilityWindow::Rule::kQuality ? "quality" : "position";
}

StabilityWindow::StabilityWindow(int window, double radius_m, bool consecutive)
    : window_(window), radius_(radius_m), consecutive_(consecutive) {
  if (window < 1)
    throw ConfigError("grasp.stability_window: " + std::to_string(window) + " must be at least 1");
  if (!(std::isfinite(radius_m) && radius_m >= 0.0))
    throw ConfigError("grasp.stability_radius_voxels: radius " + std::to_string(radius_m) +
                      " m must be finite and >= 0");
}

StabilityWindow::StabilityWindow(int window, const GridSpec& grid, double quality_threshold)
    : window_(window), rule_(Rule::kQuality), grid_(grid), quality_threshold_(quality_threshold) {
  if (window < 1)
    throw ConfigError("grasp.stability_window: " + std::to_string(window) + " must be at least 1");
}

StabilityWindow::StabilityWindow(const GraspConfig& config, const GridSpec& grid)
    : StabilityWindow(config.stability_window, config.stability_radius_voxels * grid.voxel_size(),
                      config.stability_consecutive) {
  if (parse_stability_rule(config.stability_rule) == Rule::kQuality) {
    rule_ = Rule::kQuality;
    grid_ = grid;
    quality_threshold_ = config.quality_threshold;
    consecutive_ = true;
  }
}

StabilityWindow::StabilityWindow(const GraspConfig& config, double voxel_size)
    : StabilityWindow(config.stability_window, config.stability_radius_voxels * voxel_size,
                      config.stability_consecutive) {}

void StabilityWindow::reset() {
  views_ = 0;
  support_ = 0;
  mean_ok_ = true;
  candidate_.reset();
  history_.clear();
}

bool StabilityWindow::update(const std::vector<Grasp>& valid_grasps) {
  ++views_;
  std::vector<std::pair<Eigen::Vector3d, double>> tick;
  tick.reserve(valid_grasps.size());
  candidate_.reset();
  for (const Grasp& g : valid_grasps) {
    tick.emplace_back(g.position(), g.quality);
    if (!candidate_ || g.quality > candidate_->quality) candidate_ = g;
  }
  history_.push_back(std::move(tick));
  // Consecutive counting never looks further back than T ticks.
  if (consecutive_)
    while (static_cast<int>(history_.size()) > window_) history_.pop_front();

  support_ = 0;
  mean_ok_ = true;
  if (!candidate_) return false;
  if (rule_ == Rule::kQuality) {
    update_quality_rule();
    return ready();
  }
  const Eigen::Vector3d c = candidate_->position();
  const double r2 = radius_ * radius_;
  for (auto it = history_.rbegin(); it != history_.rend(); ++it) {
    bool supports = false;
    for (const auto& [p, q] : *it)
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

void StabilityWindow::update_quality_rule() {
  const VoxelIndex cell = grid_->voxel_of(candidate_->position());
  double sum = 0.0;
  for (auto it = history_.rbegin(); it != history_.rend(); ++it) {
    double best = -1.0;
    for (const auto& [p, q] : *it)
      if (grid_->voxel_of(p) == cell) best = std::max(best, q);
    if (best < 0.0) break;
    ++support_;
    sum += best;
  }
  mean_ok_ = support_ > 0 && sum / support_ > quality_threshold_;
}

}  // namespace nbvgrasp::grasp
