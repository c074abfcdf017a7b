#pragma once

#include <string>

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

}  // namespace nbvgrasp::sim
