// libFuzzer target: the text files of a TUM RGB-D sequence (groundtruth.txt, rgb.txt / depth.txt,
// associations), each reader on the same bytes, and trajectory interpolation on what loads.

#include <cmath>
#include <cstdint>
#include <string>

#include "fuzz_util.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/replay/recording.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace nbvgrasp;
  const std::string path = fuzz::write_input("tum.txt", data, size);
  try {
    const auto trajectory = replay::read_tum_trajectory(path);
    for (std::size_t i = 0; i < trajectory.size(); ++i) {
      fuzz::require(is_valid_pose(trajectory[i].pose, 1e-6),
                    "trajectory pose is a rigid transform");
      fuzz::require(i == 0 || trajectory[i].timestamp > trajectory[i - 1].timestamp,
                    "increasing stamps");
    }
    if (!trajectory.empty()) {
      const double t0 = trajectory.front().timestamp, t1 = trajectory.back().timestamp;
      for (double f : {0.0, 0.25, 0.5, 1.0}) {
        const auto p = replay::interpolate_trajectory(trajectory, t0 + f * (t1 - t0), 1e300);
        if (std::isfinite(t1 - t0))
          fuzz::require(p.has_value(), "a stamp inside the trajectory interpolates");
        if (p) fuzz::require(is_valid_pose(*p, 1e-6), "interpolated pose is a rigid transform");
      }
      fuzz::require(!replay::interpolate_trajectory(trajectory, std::nan(""), 1.0), "NaN stamp");
    }
  } catch (const Error&) {
  }
  try {
    const auto list = replay::read_tum_image_list(path);
    for (std::size_t i = 1; i < list.size(); ++i)
      fuzz::require(list[i].timestamp > list[i - 1].timestamp, "increasing");
  } catch (const Error&) {
  }
  try {
    const auto pairs = replay::read_tum_associations(path);
    for (const auto& [rgb, depth] : pairs)
      fuzz::require(depth.path.find("depth") != std::string::npos, "depth path");
  } catch (const Error&) {
  }
  return 0;
}
