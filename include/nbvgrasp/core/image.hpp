#pragma once

#include <array>
#include <cstdint>
#include <vector>

namespace nbvgrasp {

/// Dense row-major image; pixel (u, v) = (column, row). Plain data so that every module can share
/// it without depending on OpenCV; PNG I/O lives in sim/image_io.
template <class T>
struct Image {
  int width = 0;
  int height = 0;
  std::vector<T> data;

  Image() = default;
  Image(int w, int h, const T& fill = T())
      : width(w), height(h), data(static_cast<std::size_t>(w) * h, fill) {}

  bool empty() const { return data.empty(); }
  T& at(int u, int v) { return data[static_cast<std::size_t>(v) * width + u]; }
  const T& at(int u, int v) const { return data[static_cast<std::size_t>(v) * width + u]; }
  bool contains(int u, int v) const { return u >= 0 && v >= 0 && u < width && v < height; }
};

using Rgb = std::array<std::uint8_t, 3>;
/// Depth in metres along the optical axis; 0 = no return.
using DepthImage = Image<float>;
/// Instance labels; see sim::RgbdRenderer for the convention (0 background, 1 table, 2 + i object
/// i).
using InstanceImage = Image<std::uint16_t>;
using RgbImage = Image<Rgb>;
/// Binary mask: non-zero = inside.
using Mask = Image<std::uint8_t>;

}  // namespace nbvgrasp
