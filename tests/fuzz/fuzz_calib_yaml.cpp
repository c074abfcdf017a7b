// libFuzzer target: the YAML files of a calibration recording and its result (camera.yaml,
// board.yaml, calib.yaml; docs/CALIBRATION.md). Every input is offered to all three loaders.

#include <cmath>
#include <cstdint>
#include <string>

#include "fuzz_util.hpp"
#include "nbvgrasp/calib/calibration_io.hpp"
#include "nbvgrasp/calib/recording.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/geometry.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace nbvgrasp;
  const std::string path = fuzz::write_input("camera.yaml", data, size);
  try {
    const calib::CameraModel cam = calib::load_camera_yaml(path);
    cam.intrinsics.validate();
    for (double d : cam.distortion) fuzz::require(std::isfinite(d), "finite distortion");
    (void)cam.undistort({cam.intrinsics.cx + 1.0, cam.intrinsics.cy + 1.0});
  } catch (const Error&) {
  }
  try {
    const calib::BoardSpec board = calib::load_board_yaml(path);
    board.validate();
    (void)board.corner_position(board.corner_count() - 1);
  } catch (const Error&) {
  }
  try {
    const calib::CameraCalibration c = calib::load_camera_calibration(path);
    fuzz::require(is_valid_pose(c.T_flange_camera, 1e-6), "T_flange_camera is a rigid transform");
    fuzz::require(is_valid_pose(c.T_base_board, 1e-6), "T_base_board is a rigid transform");
    if (c.camera) c.camera->intrinsics.validate();
  } catch (const Error&) {
  }
  return 0;
}
