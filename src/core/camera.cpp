#include "nbvgrasp/core/camera.hpp"

#include <cmath>
#include <string>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp {

void PinholeIntrinsics::validate() const {
  // The upper bound keeps a typo in a camera file from turning into a multi-gigabyte image buffer.
  constexpr int kMaxSide = 32768;
  if (width <= 0 || height <= 0 || width > kMaxSide || height > kMaxSide)
    throw InputError("camera intrinsics: image size must be 1.." + std::to_string(kMaxSide) +
                     " pixels per side, got " + std::to_string(width) + "x" +
                     std::to_string(height));
  if (!(std::isfinite(fx) && fx > 0 && std::isfinite(fy) && fy > 0))
    throw InputError("camera intrinsics: fx and fy must be positive and finite");
  if (!(std::isfinite(cx) && std::isfinite(cy)))
    throw InputError("camera intrinsics: cx and cy must be finite");
}

Eigen::Matrix3d PinholeIntrinsics::matrix() const {
  Eigen::Matrix3d K;
  K << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return K;
}

PinholeIntrinsics PinholeIntrinsics::scaled(double factor) const {
  PinholeIntrinsics s = *this;
  s.width = std::max(1, static_cast<int>(std::lround(width * factor)));
  s.height = std::max(1, static_cast<int>(std::lround(height * factor)));
  s.fx = fx * factor;
  s.fy = fy * factor;
  // Pixel centres sit at integer coordinates: the image edge is at -0.5.
  s.cx = (cx + 0.5) * factor - 0.5;
  s.cy = (cy + 0.5) * factor - 0.5;
  return s;
}

}  // namespace nbvgrasp
