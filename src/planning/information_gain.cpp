#include "nbvgrasp/planning/information_gain.hpp"

#include <algorithm>
#include <limits>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"

namespace nbvgrasp::planning {

namespace {

// One ray of the sensor model. Out of line on purpose: in a small function the traversal state and
// the visitor's state stay in registers (inlined into visible_set they spilled to the stack, 20%
// slower).
__attribute__((noinline)) std::int64_t cast_ray(const VoxelRayCaster& caster,
                                                const Eigen::Vector3d& origin,
                                                const Eigen::Vector3d& dir,
                                                const std::uint8_t* state, std::uint64_t* seen,
                                                std::uint8_t informative,
                                                std::vector<std::uint32_t>* out) {
  constexpr std::uint8_t kPositive = 1, kNegative = 2,
                         kUnobserved = 4;  // as InformationGain's states
  std::uint8_t prev = kUnobserved;
  return caster.traverse(origin, dir, [&](const VoxelIndex&, std::size_t lin) {
    const std::uint8_t s = state[lin];
    if (s & informative) {
      // An observed front surface: the ray approaches, from observed free space, a surface an
      // earlier view saw from this side. Nothing from here on is visible.
      if (s == kNegative && prev == kPositive) return false;
      std::uint64_t& word = seen[lin >> 6];
      const std::uint64_t bit = std::uint64_t{1} << (lin & 63);
      if (!(word & bit)) {
        word |= bit;
        out->push_back(static_cast<std::uint32_t>(lin));
      }
    }
    prev = s;
    return true;
  });
}

}  // namespace

InformationGainOptions InformationGainOptions::from_config(const Config& config) {
  InformationGainOptions o;
  o.ray_stride_px = config.planner.ray_stride_px;
  o.working_distance = config.planner.hemisphere_radius;
  o.count_unobserved = config.planner.count_unobserved;
  return o;
}

InformationGain::InformationGain(const GridSpec& grid, const PinholeIntrinsics& K,
                                 InformationGainOptions options)
    : grid_(grid),
      K_(K),
      options_(options),
      caster_(grid, K, options.ray_stride_px, options.working_distance),
      state_(grid.voxel_count(), kUnobserved),
      seen_((grid.voxel_count() + 63) / 64, 0) {}

void InformationGain::set_map(const perception::TsdfVolume& tsdf) {
  const GridSpec& g = tsdf.grid();
  if (g.resolution() != grid_.resolution() || g.size() != grid_.size() ||
      g.origin() != grid_.origin())
    throw InputError("InformationGain: the TSDF grid differs from the planner's grid (resolution " +
                     std::to_string(g.resolution()) + " vs " + std::to_string(grid_.resolution()) +
                     ")");
  const std::vector<float>& values = tsdf.values();
  const std::vector<float>& weights = tsdf.weights();
  for (std::size_t i = 0; i < state_.size(); ++i)
    state_[i] = weights[i] > 0.0f ? (values[i] < 0.0f ? kNegative : kPositive) : kUnobserved;
  has_map_ = true;
}

VisibleSet InformationGain::visible_set(const Pose& T_world_camera) {
  if (!has_map_) throw InputError("InformationGain: set_map() before visible_set()");
  if (!is_valid_pose(T_world_camera))
    throw InputError("InformationGain: camera pose is not a rigid transform");
  VisibleSet out;
  out.voxels.reserve(reserve_);
  std::fill(seen_.begin(), seen_.end(), 0);
  const Eigen::Vector3d origin = T_world_camera.translation();
  const Eigen::Matrix3d R = T_world_camera.linear();
  // Rays outside the image rectangle that bounds W's projected corners cannot hit W (valid when
  // every corner lies in front of the camera; otherwise no ray is skipped).
  double u_lo = -std::numeric_limits<double>::infinity(), u_hi = -u_lo, v_lo = u_lo, v_hi = u_hi;
  {
    const Pose T_camera_world = T_world_camera.inverse();
    const Aabb b = grid_.bounds();
    bool all_front = true;
    double ul = u_hi, uh = u_lo, vl = u_hi, vh = u_lo;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d corner((k & 1) ? b.max.x() : b.min.x(), (k & 2) ? b.max.y() : b.min.y(),
                                   (k & 4) ? b.max.z() : b.min.z());
      const Eigen::Vector3d pc = T_camera_world * corner;
      if (pc.z() <= 1e-9) {
        all_front = false;
        break;
      }
      const Eigen::Vector2d uv = K_.project(pc);
      ul = std::min(ul, uv.x());
      uh = std::max(uh, uv.x());
      vl = std::min(vl, uv.y());
      vh = std::max(vh, uv.y());
    }
    if (all_front) {
      u_lo = ul - 1.0;
      u_hi = uh + 1.0;
      v_lo = vl - 1.0;
      v_hi = vh + 1.0;
    }
  }
  const std::uint8_t* state = state_.data();
  std::uint64_t* seen = seen_.data();
  // Voxels that can carry gain: rear side, and unobserved ones when they count. Only these are
  // recorded (and de-duplicated); free-space voxels only feed the stop rule.
  const std::uint8_t informative =
      options_.count_unobserved ? std::uint8_t{kNegative | kUnobserved} : std::uint8_t{kNegative};
  const auto& rays = caster_.camera_rays();
  const auto& pixels = caster_.ray_pixels();
  for (std::size_t r = 0; r < rays.size(); ++r) {
    const Eigen::Vector2d& px = pixels[r];
    if (px.x() < u_lo || px.x() > u_hi || px.y() < v_lo || px.y() > v_hi) continue;
    ++out.rays;
    out.voxel_steps +=
        cast_ray(caster_, origin, R * rays[r], state, seen, informative, &out.voxels);
  }
  reserve_ = std::max(reserve_, out.voxels.size() + out.voxels.size() / 4);
  return out;
}

ViewGain InformationGain::evaluate(const VisibleSet& visible, const VoxelBox& box,
                                   double alpha) const {
  if (!(alpha >= 0.0 && alpha <= 1.0)) throw InputError("InformationGain: alpha must be in [0, 1]");
  ViewGain g;
  const bool unobserved = options_.count_unobserved;
  for (std::uint32_t lin : visible.voxels) {
    const std::uint8_t s = state_[lin];
    if (!(s == kNegative || (unobserved && s == kUnobserved))) continue;
    ++g.counted;
    if (box.contains(grid_.unlinear(lin))) ++g.counted_in_box;
  }
  g.geometric = static_cast<double>(g.counted) / static_cast<double>(grid_.voxel_count());
  g.semantic =
      box.empty() ? 0.0 : static_cast<double>(g.counted_in_box) / static_cast<double>(box.count());
  g.combined = (1.0 - alpha) * g.geometric + alpha * g.semantic;
  return g;
}

GainResult InformationGain::evaluate_views(const perception::TsdfVolume& tsdf,
                                           const std::vector<Pose>& views, const VoxelBox& box,
                                           double alpha) {
  set_map(tsdf);
  GainResult r;
  r.gains.reserve(views.size());
  for (const Pose& T : views) {
    const VisibleSet vs = visible_set(T);
    r.voxel_steps += vs.voxel_steps;
    r.rays += vs.rays;
    r.gains.push_back(evaluate(vs, box, alpha));
  }
  r.best = argmax_combined(r.gains);
  return r;
}

int argmax_combined(const std::vector<ViewGain>& gains) {
  int best = -1;
  for (std::size_t i = 0; i < gains.size(); ++i)
    if (best < 0 || gains[i].combined > gains[best].combined) best = static_cast<int>(i);
  return best;
}

}  // namespace nbvgrasp::planning
