#pragma once

// Base64 for images that arrive over a pipe or socket (serve), and the in-memory PNG codecs of
// sim/image_io.hpp under the names replay uses. Every error is an InputError that starts with
// `what` (a file name or a message field).

#include <cstdint>
#include <string>
#include <vector>

#include "nbvgrasp/core/image.hpp"
#include "nbvgrasp/sim/image_io.hpp"

namespace nbvgrasp::replay {

/// RFC 4648 base64 (standard alphabet, '=' padding optional, no whitespace inside).
std::vector<std::uint8_t> decode_base64(const std::string& text, const std::string& what);
std::string encode_base64(const std::vector<std::uint8_t>& bytes);

// The PNG codecs live with the simulator's image I/O (sim/image_io.hpp); their replay names:
using sim::decode_depth_png;
using sim::decode_mask_png;
using sim::decode_rgb_image;
using sim::encode_depth_png;
using sim::encode_mask_png;
using sim::encode_rgb_png;
using sim::read_depth_png;

}  // namespace nbvgrasp::replay
