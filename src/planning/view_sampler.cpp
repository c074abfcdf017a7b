#include "nbvgrasp/planning/view_sampler.hpp"

#include <cmath>
#include <limits>
#include <sstream>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::planning {

ViewSamplerOptions ViewSamplerOptions::from_config(const Config& config) {
  ViewSamplerOptions o;
  o.center = config.workspace.center();
  o.radius = config.planner.hemisphere_radius;
  o.count = config.planner.num_candidates;
  o.min_elevation_deg = config.planner.min_elevation_deg;
  o.initial_azimuth_deg = config.planner.initial_azimuth_deg;
  o.initial_elevation_deg = config.planner.initial_elevation_deg;
  return o;
}

void ViewSamplerOptions::validate() const {
  const auto fail = [](const std::string& field, double value, const std::string& expected) {
    std::ostringstream os;
    os << "view sampler: " << field << " = " << value << ", expected " << expected;
    throw ConfigError(os.str());
  };
  if (!center.allFinite()) fail("center", center.x(), "finite coordinates");
  if (!(radius > 0) || !std::isfinite(radius)) fail("radius", radius, "a positive number");
  if (count < 1) fail("count", count, ">= 1");
  if (!(min_elevation_deg >= -90 && min_elevation_deg <= 90))
    fail("min_elevation_deg", min_elevation_deg, "a value in [-90, 90]");
  if (rolls_deg.empty()) fail("rolls_deg (size)", 0, "at least one roll");
  if (!(fixed_view_elevation_step_deg >= 0))
    fail("fixed_view_elevation_step_deg", fixed_view_elevation_step_deg, ">= 0");
}

ViewSampler::ViewSampler(ViewSamplerOptions options, CameraIk ik)
    : options_(std::move(options)), ik_(std::move(ik)) {
  options_.validate();
  if (!ik_) throw InputError("view sampler: no IK callback given");
}

std::vector<std::pair<double, double>> ViewSampler::directions() const {
  const int n = options_.count;
  const double z_min = std::sin(deg_to_rad(options_.min_elevation_deg));
  const double golden = M_PI * (3.0 - std::sqrt(5.0));  // 2 pi (1 - 1/phi)
  std::vector<std::pair<double, double>> out;
  out.reserve(n);
  for (int k = 0; k < n; ++k) {
    // Equal area: z uniform over the spherical cap above the minimum elevation.
    const double z = z_min + (1.0 - z_min) * (k + 0.5) / n;
    const double azimuth = std::remainder(k * golden, 2 * M_PI);
    out.emplace_back(azimuth, std::asin(std::min(1.0, z)));
  }
  return out;
}

std::optional<ViewCandidate> ViewSampler::view(double azimuth, double elevation,
                                               const Joints& current) const {
  const Pose upright = hemisphere_view(options_.center, options_.radius, azimuth, elevation);
  std::optional<ViewCandidate> best;
  double best_dist = std::numeric_limits<double>::infinity();
  for (double roll_deg : options_.rolls_deg) {
    const double roll = deg_to_rad(roll_deg);
    Pose T = upright;
    T.linear() =
        upright.linear() * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const std::optional<Joints> q = ik_(T, current);
    if (!q) continue;
    const double dist = (*q - current).squaredNorm();
    if (dist < best_dist) {  // strict: the first roll listed wins ties
      best_dist = dist;
      best = ViewCandidate{T, *q, azimuth, elevation, roll, -1};
    }
  }
  return best;
}

std::vector<ViewCandidate> ViewSampler::sample(const Joints& current) const {
  std::vector<ViewCandidate> out;
  const auto dirs = directions();
  for (std::size_t k = 0; k < dirs.size(); ++k) {
    if (auto v = view(dirs[k].first, dirs[k].second, current)) {
      v->index = static_cast<int>(k);
      out.push_back(*v);
    }
  }
  return out;
}

ViewCandidate ViewSampler::fixed_view(double azimuth, double elevation, const Joints& current,
                                      int index, const char* name) const {
  const double step = deg_to_rad(options_.fixed_view_elevation_step_deg);
  for (double el = elevation;; el += step) {
    el = std::min(el, M_PI / 2);
    if (auto v = view(azimuth, el, current)) {
      v->index = index;
      return *v;
    }
    if (el >= M_PI / 2 || step <= 0) break;
  }
  std::ostringstream os;
  os << "view sampler: the " << name << " view (azimuth " << rad_to_deg(azimuth)
     << " deg, elevation " << rad_to_deg(elevation) << " deg, radius " << options_.radius
     << " m) is unreachable for every roll tried";
  if (step > 0 && elevation < M_PI / 2) os << ", up to the pole";
  throw InfeasibleError(os.str());
}

ViewCandidate ViewSampler::initial_view(const Joints& current) const {
  return fixed_view(deg_to_rad(options_.initial_azimuth_deg),
                    deg_to_rad(options_.initial_elevation_deg), current, -1, "initial");
}

ViewCandidate ViewSampler::top_view(const Joints& current) const {
  return fixed_view(deg_to_rad(options_.initial_azimuth_deg), M_PI / 2, current, -2, "top");
}

}  // namespace nbvgrasp::planning
