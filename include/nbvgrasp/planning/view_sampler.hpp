#pragma once

#include <functional>
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "nbvgrasp/core/geometry.hpp"

namespace nbvgrasp {
struct Config;
}

namespace nbvgrasp::planning {

/// Joint vector of the arm (the same type as robot::Joints; planning does not depend on robot).
using Joints = Eigen::Matrix<double, 7, 1>;

/// Reachability of a camera pose: a joint configuration placing the camera frame at T_world_camera,
/// preferably near `seed`, or nullopt. Bind robot::PandaModel::solve_ik with Frame::kCamera:
///   [&](const Pose& T, const Joints& seed) { return panda.solve_ik(T, robot::Frame::kCamera,
///   seed); }
/// Must be deterministic for the sampler to be.
using CameraIk =
    std::function<std::optional<Joints>(const Pose& T_world_camera, const Joints& seed)>;

/// One candidate viewpoint.
struct ViewCandidate {
  Pose T_world_camera = Pose::Identity();
  Joints q = Joints::Zero();  ///< IK solution reaching it
  double azimuth = 0.0;       ///< rad, from +x in the world xy-plane (pi = robot side)
  double elevation = 0.0;     ///< rad above the xy-plane through the centre
  double roll = 0.0;          ///< rad about the optical axis relative to the upright view
  int index = -1;             ///< stable id: position in the Fibonacci sequence; -1 initial, -2 top
};

struct ViewSamplerOptions {
  Eigen::Vector3d center{0.5, 0.0, 0.1};  ///< c: the workspace centre
  double radius = 0.45;                   ///< R_s
  int count = 64;                         ///< Fibonacci samples before the reachability filter
  double min_elevation_deg = 20.0;
  double initial_azimuth_deg = 180.0;
  double initial_elevation_deg = 40.0;
  /// Rolls about the optical axis tried per view (deg, relative to the upright image); the
  /// reachable one whose IK solution is nearest to the current configuration is kept.
  std::vector<double> rolls_deg{0.0, 90.0, 180.0, 270.0, 45.0, 135.0, 225.0, 315.0};
  /// A fixed view that cannot be reached is raised toward the pole in steps of this many degrees
  /// until it can (0 = never: the fixed view is then reported unreachable).
  double fixed_view_elevation_step_deg = 2.0;

  /// planner.hemisphere_radius, num_candidates, min_elevation_deg, initial_* and
  /// workspace.center().
  static ViewSamplerOptions from_config(const Config& config);
  /// Throws ConfigError naming the field when a value is out of range.
  void validate() const;
};

/// Candidate viewpoints on the view hemisphere (paper section 2.2, DESIGN section 4): equal-area
/// Fibonacci directions with elevation >= min_elevation (z = sin(elevation) uniform in
/// [sin(min_elevation), 1], azimuth advancing by the golden angle), the camera at radius R_s around
/// c looking at c (core hemisphere_view), the roll chosen for reachability; a view is kept only
/// when the IK reaches it. Deterministic; not thread safe only in that the IK callback must be.
class ViewSampler {
 public:
  ViewSampler(ViewSamplerOptions options, CameraIk ik);

  /// The `count` Fibonacci directions as (azimuth, elevation) in rad, before the reachability
  /// filter.
  std::vector<std::pair<double, double>> directions() const;

  /// Reachable candidates in Fibonacci order (ViewCandidate::index = the direction's position).
  std::vector<ViewCandidate> sample(const Joints& current) const;

  /// The view at (azimuth, elevation) with the best reachable roll, or nullopt when no roll is
  /// reachable.
  std::optional<ViewCandidate> view(double azimuth, double elevation, const Joints& current) const;

  /// The `initial` view (azimuth 180 deg, elevation 40 deg by default), raised toward the pole in
  /// fixed_view_elevation_step_deg steps while unreachable (the returned elevation says where it
  /// ended). Throws InfeasibleError when even the pole is unreachable.
  ViewCandidate initial_view(const Joints& current) const;
  /// The `top` view (elevation 90 deg). Throws InfeasibleError when unreachable.
  ViewCandidate top_view(const Joints& current) const;

  const ViewSamplerOptions& options() const { return options_; }

 private:
  ViewCandidate fixed_view(double azimuth, double elevation, const Joints& current, int index,
                           const char* name) const;

  ViewSamplerOptions options_;
  CameraIk ik_;
};

}  // namespace nbvgrasp::planning
