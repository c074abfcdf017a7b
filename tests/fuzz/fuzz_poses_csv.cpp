// libFuzzer target: poses.csv of a calibration recording (frame,x,y,z,qx,qy,qz,qw).

#include <cstdint>
#include <set>
#include <string>

#include "fuzz_util.hpp"
#include "nbvgrasp/calib/recording.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/geometry.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace nbvgrasp;
  const std::string path = fuzz::write_input("poses.csv", data, size);
  try {
    const auto poses = calib::load_poses_csv(path);
    std::set<std::string> ids;
    for (const auto& [id, T] : poses) {
      fuzz::require(ids.insert(id).second, "unique frame ids");
      fuzz::require(id.find('/') == std::string::npos && id != ".." && id != ".", "safe frame id");
      fuzz::require(is_valid_pose(T, 1e-6), "pose is a rigid transform");
    }
  } catch (const Error&) {
  }
  return 0;
}
