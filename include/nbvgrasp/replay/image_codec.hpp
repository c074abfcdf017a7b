#pragma once

// In-memory image decoding for data that arrives over a pipe or socket (serve) and for recorded
// depth files with a depth scale. OpenCV stays inside the .cpp. Every error is an InputError that
// starts with `what` (a file name or a message field).

#include <cstdint>
#include <string>
#include <vector>

#include "nbvgrasp/core/image.hpp"

namespace nbvgrasp::replay {

/// RFC 4648 base64 (standard alphabet, '=' padding optional, no whitespace inside).
std::vector<std::uint8_t> decode_base64(const std::string& text, const std::string& what);
std::string encode_base64(const std::vector<std::uint8_t>& bytes);

/// A 16-bit single-channel PNG of depth in 1/depth_scale m (0 = no return) into metres.
DepthImage decode_depth_png(const std::vector<std::uint8_t>& png, double depth_scale,
                            const std::string& what);
/// Same from a file.
DepthImage read_depth_png(const std::string& path, double depth_scale);
/// 8-bit colour (or grey) PNG/JPEG bytes into RGB.
RgbImage decode_rgb_image(const std::vector<std::uint8_t>& bytes, const std::string& what);
/// A mask PNG (the `files` detector's rule: 8/16-bit, 1 channel non-zero = inside, or 3/4
/// channels with any colour channel non-zero) into a 0/1 mask.
Mask decode_mask_png(const std::vector<std::uint8_t>& png, const std::string& what);
/// PNG bytes of images (for clients and tests): 16-bit depth in 1/depth_scale m, 8-bit mask.
std::vector<std::uint8_t> encode_depth_png(const DepthImage& depth, double depth_scale);
std::vector<std::uint8_t> encode_mask_png(const Mask& mask);
std::vector<std::uint8_t> encode_rgb_png(const RgbImage& rgb);

}  // namespace nbvgrasp::replay
