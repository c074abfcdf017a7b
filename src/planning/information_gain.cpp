#include "nbvgrasp/planning/information_gain.hpp"

#include <algorithm>
#include <array>
#include <limits>
#include <optional>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"
#include "ray_arena.hpp"

namespace nbvgrasp::planning {

namespace {

constexpr std::uint8_t kPositive = 1, kNegative = 2, kUnobserved = 4;  // as InformationGain's

// The visitor of one ray: records an informative voxel the first time the view reaches it and
// says whether the ray goes on. `prev` is the state of the previous voxel of the ray.
inline bool visit_voxel(std::size_t lin, std::uint8_t s, std::uint8_t* prev, std::uint64_t* seen,
                        std::uint8_t informative, std::vector<std::uint32_t>* out) {
  if (s & informative) {
    // An observed front surface: the ray approaches, from observed free space, a surface an
    // earlier view saw from this side. Nothing from here on is visible.
    if (s == kNegative && *prev == kPositive) return false;
    std::uint64_t& word = seen[lin >> 6];
    const std::uint64_t bit = std::uint64_t{1} << (lin & 63);
    if (!(word & bit)) {
      word |= bit;
      out->push_back(static_cast<std::uint32_t>(lin));
    }
  }
  *prev = s;
  return true;
}

// One ray of the sensor model. Out of line on purpose: in a small function the traversal state and
// the visitor's state stay in registers (inlined into visible_set they spill to the stack, which
// is slower: docs/PERFORMANCE.md, "Measurements behind the code").
__attribute__((noinline)) std::int64_t cast_ray(const VoxelRayCaster& caster,
                                                const Eigen::Vector3d& origin,
                                                const Eigen::Vector3d& dir,
                                                const std::uint8_t* state, std::uint64_t* seen,
                                                std::uint8_t informative,
                                                std::vector<std::uint32_t>* out) {
  std::uint8_t prev = kUnobserved;
  return caster.traverse(origin, dir, [&](const VoxelIndex&, std::size_t lin) {
    return visit_voxel(lin, state[lin], &prev, seen, informative, out);
  });
}

// cast_ray that also writes the voxels it visits to `list` (room for 3 n: a ray crosses at most
// that many). Returns the number written, which is the number visited; sets `*stopped` when the
// stop rule ended the ray before the grid exit (the list is then a prefix of the ray).
template <class Index>
__attribute__((noinline)) std::size_t cast_and_record_ray(
    const VoxelRayCaster& caster, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
    const std::uint8_t* state, std::uint64_t* seen, std::uint8_t informative,
    std::vector<std::uint32_t>* out, Index* list, bool* stopped) {
  std::uint8_t prev = kUnobserved;
  bool live = true;
  const std::int64_t n = caster.traverse(origin, dir, [&](const VoxelIndex&, std::size_t lin) {
    *list++ = static_cast<Index>(lin);
    live = visit_voxel(lin, state[lin], &prev, seen, informative, out);
    return live;
  });
  *stopped = !live;
  return static_cast<std::size_t>(n);
}

// The rest of a ray whose remembered prefix of `skip` voxels the sensor model passed without
// stopping (`prev`: the state of the prefix's last voxel): traverses it again from the start and
// visits the voxels after the prefix. With a `list` (room for 3 n), writes all its voxels to the
// grid exit there and sets `*written`. Returns the voxels visited after the prefix.
template <class Index>
__attribute__((noinline)) std::int64_t resume_ray(
    const VoxelRayCaster& caster, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
    std::size_t skip, std::uint8_t prev, const std::uint8_t* state, std::uint64_t* seen,
    std::uint8_t informative, std::vector<std::uint32_t>* out, Index* list, std::size_t* written) {
  std::size_t k = 0;
  bool live = true;
  std::int64_t visited = 0;
  caster.traverse(origin, dir, [&](const VoxelIndex&, std::size_t lin) {
    if (list) list[k] = static_cast<Index>(lin);
    if (k++ >= skip && live) {
      ++visited;
      live = visit_voxel(lin, state[lin], &prev, seen, informative, out);
    }
    return list != nullptr || live;
  });
  *written = list ? k : 0;
  return visited;
}

// The sensor model along a remembered ray: the same visits as cast_ray, from a list. Sets
// `*stopped` when the stop rule ended it, else leaves in `*prev` the state of the last voxel.
template <class Index>
inline std::int64_t walk_ray(const Index* begin, const Index* end, const std::uint8_t* state,
                             std::uint64_t* seen, std::uint8_t informative,
                             std::vector<std::uint32_t>* out, std::uint8_t* prev, bool* stopped) {
  std::uint8_t p = kUnobserved;
  for (const Index* v = begin; v != end; ++v) {
    const std::size_t lin = *v;
    if (!visit_voxel(lin, state[lin], &p, seen, informative, out)) {
      *stopped = true;
      return v - begin + 1;
    }
  }
  *stopped = false;
  *prev = p;
  return end - begin;
}

// The cache key of a pose: its 3 x 4 matrix entries, bit for bit.
std::array<double, 12> pose_key(const Pose& T) {
  std::array<double, 12> key;
  const Eigen::Matrix<double, 3, 4> m = T.matrix().topRows<3>();
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 3; ++r) key[static_cast<std::size_t>(3 * c + r)] = m(r, c);
  return key;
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

InformationGain::~InformationGain() = default;
InformationGain::InformationGain(InformationGain&&) noexcept = default;
InformationGain& InformationGain::operator=(InformationGain&&) noexcept = default;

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
  // Voxels that can carry gain: rear side, and unobserved ones when they count. Only these are
  // recorded (and de-duplicated); free-space voxels only feed the stop rule.
  const std::uint8_t informative =
      options_.count_unobserved ? std::uint8_t{kNegative | kUnobserved} : std::uint8_t{kNegative};
  const bool narrow = grid_.voxel_count() <= (std::size_t{1} << 16);
  const PoseKey key = pose_key(T_world_camera);
  const auto hit = cache_.find(key);
  if (hit != cache_.end()) {
    if (narrow)
      walk<std::uint16_t>(T_world_camera, informative, hit->second, &out);
    else
      walk<std::uint32_t>(T_world_camera, informative, hit->second, &out);
  } else {
    // Remembered if a whole cast fits: every ray to 3 n voxels, and its CachedRay entry.
    const std::size_t rays = caster_.camera_rays().size();
    const std::size_t worst =
        rays * (sizeof(CachedRay) +
                3 * static_cast<std::size_t>(grid_.resolution()) * (narrow ? 2 : 4)) +
        16;
    // At most 4 GiB, so that the 32-bit element offsets of CachedRay cannot overflow.
    if (!arena_ && options_.ray_cache_bytes >= worst)
      arena_ = std::make_unique<RayArena>(std::min(options_.ray_cache_bytes, std::size_t{1} << 32));
    const bool record = arena_ && arena_->room() >= worst;
    const std::optional<CachedPose> remembered =
        narrow ? cast<std::uint16_t>(T_world_camera, informative, record, &out)
               : cast<std::uint32_t>(T_world_camera, informative, record, &out);
    if (remembered) cache_.emplace(key, *remembered);
  }
  reserve_ = std::max(reserve_, out.voxels.size() + out.voxels.size() / 4);
  return out;
}

template <class Index>
void InformationGain::walk(const Pose& T_world_camera, std::uint8_t informative,
                           const CachedPose& pose, VisibleSet* out) {
  const std::uint8_t* state = state_.data();
  std::uint64_t* seen = seen_.data();
  const std::size_t n = static_cast<std::size_t>(grid_.resolution());
  CachedRay* rays = reinterpret_cast<CachedRay*>(arena_->base() + pose.rays_offset);
  for (std::uint32_t i = 0; i < pose.count; ++i) {
    CachedRay& ray = rays[i];
    // Loaded per ray on purpose: hoisted out of the loop it is slower (docs/PERFORMANCE.md).
    const Index* base = reinterpret_cast<const Index*>(arena_->base());
    std::uint8_t prev = kUnobserved;
    bool stopped = false;
    out->voxel_steps += walk_ray(base + ray.begin, base + ray.end, state, seen, informative,
                                 &out->voxels, &prev, &stopped);
    if (stopped || ray.complete) continue;
    // The ray now passes the voxel where it stopped when it was remembered: continue it, and
    // remember it whole if there is room (its old prefix stays unused).
    Index* list =
        arena_->room() >= 3 * n * sizeof(Index) ? reinterpret_cast<Index*>(arena_->top()) : nullptr;
    std::size_t written = 0;
    out->voxel_steps +=
        resume_ray(caster_, T_world_camera.translation(),
                   T_world_camera.linear() * caster_.camera_rays()[ray.ray], ray.end - ray.begin,
                   prev, state, seen, informative, &out->voxels, list, &written);
    if (!list) continue;
    ray.begin = static_cast<std::uint32_t>(arena_->used() / sizeof(Index));
    ray.end = static_cast<std::uint32_t>(ray.begin + written);
    ray.complete = 1;
    arena_->commit(written * sizeof(Index));
  }
  out->rays = static_cast<int>(pose.count);
}

template <class Index>
std::optional<InformationGain::CachedPose> InformationGain::cast(const Pose& T_world_camera,
                                                                 std::uint8_t informative,
                                                                 bool record, VisibleSet* out) {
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
  const auto& rays = caster_.camera_rays();
  const auto& pixels = caster_.ray_pixels();
  // Recording writes the voxel lists straight into the arena (the caller checked the room), the
  // rays into scratch_rays_, copied behind them at the end.
  Index* const list = record ? reinterpret_cast<Index*>(arena_->top()) : nullptr;
  const std::size_t first = record ? arena_->used() / sizeof(Index) : 0;
  std::size_t written = 0;
  scratch_rays_.clear();
  for (std::size_t r = 0; r < rays.size(); ++r) {
    const Eigen::Vector2d& px = pixels[r];
    if (px.x() < u_lo || px.x() > u_hi || px.y() < v_lo || px.y() > v_hi) continue;
    ++out->rays;
    const Eigen::Vector3d dir = R * rays[r];
    if (!record) {
      out->voxel_steps += cast_ray(caster_, origin, dir, state, seen, informative, &out->voxels);
      continue;
    }
    bool stopped = false;
    const std::size_t n = cast_and_record_ray(caster_, origin, dir, state, seen, informative,
                                              &out->voxels, list + written, &stopped);
    out->voxel_steps += static_cast<std::int64_t>(n);
    CachedRay ray;
    ray.begin = static_cast<std::uint32_t>(first + written);
    ray.end = static_cast<std::uint32_t>(first + written + n);
    ray.ray = static_cast<std::uint32_t>(r);
    ray.complete = !stopped;
    scratch_rays_.push_back(ray);
    written += n;
  }
  if (!record) return std::nullopt;
  arena_->commit(written * sizeof(Index));
  CachedPose pose;
  pose.rays_offset = arena_->used();
  pose.count = static_cast<std::uint32_t>(scratch_rays_.size());
  std::copy(scratch_rays_.begin(), scratch_rays_.end(),
            reinterpret_cast<CachedRay*>(arena_->top()));
  arena_->commit(scratch_rays_.size() * sizeof(CachedRay));
  return pose;
}

std::size_t InformationGain::cached_bytes() const { return arena_ ? arena_->used() : 0; }

void InformationGain::clear_ray_cache() {
  cache_.clear();
  if (arena_) arena_->clear();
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
  // Paper section 2.2.3: with no semantic detection (B_t empty) eq. 4 reduces to G_g, whatever
  // alpha; (1 - alpha) G_g would make every candidate score 0 at alpha = 1.
  g.combined = box.empty() ? g.geometric : (1.0 - alpha) * g.geometric + alpha * g.semantic;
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
