#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "nbvgrasp/core/image.hpp"

namespace nbvgrasp::sim {

// PNG input/output of the shared image types. Every error is an InputError naming the file.

/// 16-bit single-channel PNG in millimetres (RealSense convention): round(1000 d), 0 = no return;
/// depths above 65.535 m and non-finite values are written as 0.
void write_depth_png_mm(const std::string& path, const DepthImage& depth);
/// Reads a 16-bit single-channel millimetre PNG into metres.
DepthImage read_depth_png_mm(const std::string& path);

/// 16-bit single-channel PNG of the instance labels.
void write_instance_png(const std::string& path, const InstanceImage& instance);
InstanceImage read_instance_png(const std::string& path);

/// 8-bit RGB PNG.
void write_rgb_png(const std::string& path, const RgbImage& rgb);
/// Reads an 8-bit colour (or grey, replicated) PNG.
RgbImage read_rgb_png(const std::string& path);

/// Reads a mask PNG (any single-channel 8- or 16-bit image): non-zero = inside, stored as 1.
Mask read_mask_png(const std::string& path);
/// Writes a mask as an 8-bit PNG with 255 for inside.
void write_mask_png(const std::string& path, const Mask& mask);

/// In memory (recordings, the serve protocol); every error is an InputError starting with `what`
/// (a file name or a message field). PNG bytes of an RGB image and of a mask (255 = inside), and
/// 8-bit colour (or grey) PNG/JPEG bytes into RGB.
std::vector<std::uint8_t> encode_rgb_png(const RgbImage& rgb);
RgbImage decode_rgb_image(const std::vector<std::uint8_t>& bytes, const std::string& what);
std::vector<std::uint8_t> encode_mask_png(const Mask& mask);
/// A 16-bit single-channel PNG of depth in 1/depth_scale m (0 = no return) into metres.
DepthImage decode_depth_png(const std::vector<std::uint8_t>& png, double depth_scale,
                            const std::string& what);
/// Same from a file.
DepthImage read_depth_png(const std::string& path, double depth_scale);
/// A mask PNG (the `files` detector's rule: 8/16-bit, 1 channel non-zero = inside, or 3/4
/// channels with any colour channel non-zero) into a 0/1 mask.
Mask decode_mask_png(const std::vector<std::uint8_t>& png, const std::string& what);
/// PNG bytes of images (for clients and tests): 16-bit depth in 1/depth_scale m, 8-bit mask.
std::vector<std::uint8_t> encode_depth_png(const DepthImage& depth, double depth_scale);

}  // namespace nbvgrasp::sim
