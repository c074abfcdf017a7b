// The hand-eye method names, apart from the solvers (hand_eye.cpp, OpenCV calib3d) so that reading
// and writing calibration files needs neither OpenCV nor Ceres.
#include <string>
#include <vector>

#include "nbvgrasp/calib/hand_eye.hpp"
#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::calib {

const char* to_string(HandEyeMethod m) {
  switch (m) {
    case HandEyeMethod::kTsai:
      return "tsai";
    case HandEyeMethod::kPark:
      return "park";
    case HandEyeMethod::kHoraud:
      return "horaud";
    case HandEyeMethod::kAndreff:
      return "andreff";
    case HandEyeMethod::kDaniilidis:
      return "daniilidis";
  }
  return "?";
}

HandEyeMethod parse_hand_eye_method(const std::string& name) {
  for (HandEyeMethod m : all_hand_eye_methods())
    if (name == to_string(m)) return m;
  throw NotFoundError("unknown hand-eye method '" + name +
                      "' (expected tsai, park, horaud, andreff or daniilidis)");
}

const std::vector<HandEyeMethod>& all_hand_eye_methods() {
  static const std::vector<HandEyeMethod> methods = {
      HandEyeMethod::kTsai, HandEyeMethod::kPark, HandEyeMethod::kHoraud, HandEyeMethod::kAndreff,
      HandEyeMethod::kDaniilidis};
  return methods;
}

}  // namespace nbvgrasp::calib
