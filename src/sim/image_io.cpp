#include "nbvgrasp/sim/image_io.hpp"

#include <cmath>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::sim {
namespace {

void write_png(const std::string& path, const cv::Mat& mat) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, mat);
  } catch (const cv::Exception& e) {
    throw InputError(path + ": cannot write PNG: " + e.what());
  }
  if (!ok)
    throw InputError(path + ": cannot write PNG (does the directory exist and end in .png?)");
}

cv::Mat read_png(const std::string& path, int flags) {
  cv::Mat mat;
  try {
    mat = cv::imread(path, flags);
  } catch (const cv::Exception& e) {
    throw InputError(path + ": cannot read image: " + e.what());
  }
  if (mat.empty()) throw InputError(path + ": cannot read image (missing file or not a PNG/JPEG)");
  return mat;
}

std::string describe(const cv::Mat& m) {
  const int depth = m.depth();
  const char* type = depth == CV_8U ? "8-bit" : depth == CV_16U ? "16-bit" : "non-integer";
  return std::string(type) + " with " + std::to_string(m.channels()) + " channel(s)";
}

// Decoding a hostile PNG may ask for a huge allocation before it fails; no camera in use comes
// near this many pixels.
constexpr long kMaxPixels = 4096L * 4096L;

cv::Mat decode(const std::vector<std::uint8_t>& bytes, int flags, const std::string& what) {
  if (bytes.empty()) throw InputError(what + ": empty image data");
  cv::Mat mat;
  try {
    const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1,
                         const_cast<std::uint8_t*>(bytes.data()));
    mat = cv::imdecode(buffer, flags);
  } catch (const cv::Exception& e) {
    throw InputError(what + ": cannot decode image: " + e.what());
  }
  if (mat.empty()) throw InputError(what + ": cannot decode image (not a PNG/JPEG?)");
  if (static_cast<long>(mat.rows) * mat.cols > kMaxPixels)
    throw InputError(what + ": image of " + std::to_string(mat.cols) + " x " +
                     std::to_string(mat.rows) + " pixels is larger than supported (4096 x 4096)");
  return mat;
}

std::vector<std::uint8_t> encode(const cv::Mat& mat) {
  std::vector<std::uint8_t> out;
  if (!cv::imencode(".png", mat, out)) throw InputError("cannot encode PNG");
  return out;
}

cv::Mat rgb_to_mat(const RgbImage& rgb) {
  cv::Mat mat(rgb.height, rgb.width, CV_8UC3);
  for (int v = 0; v < rgb.height; ++v)
    for (int u = 0; u < rgb.width; ++u) {
      const Rgb& c = rgb.at(u, v);
      mat.at<cv::Vec3b>(v, u) = cv::Vec3b(c[2], c[1], c[0]);  // OpenCV stores BGR
    }
  return mat;
}

// `what` names the image in the message when it is not 8-bit colour.
RgbImage mat_to_rgb(const cv::Mat& mat, const std::string& what) {
  if (mat.depth() != CV_8U || mat.channels() != 3)
    throw InputError(what + ": expected an 8-bit colour image, got " + describe(mat));
  RgbImage out(mat.cols, mat.rows);
  for (int v = 0; v < mat.rows; ++v)
    for (int u = 0; u < mat.cols; ++u) {
      const cv::Vec3b c = mat.at<cv::Vec3b>(v, u);
      out.at(u, v) = {c[2], c[1], c[0]};
    }
  return out;
}

cv::Mat mask_to_mat(const Mask& mask) {
  cv::Mat mat(mask.height, mask.width, CV_8UC1);
  for (int v = 0; v < mask.height; ++v)
    for (int u = 0; u < mask.width; ++u) mat.at<std::uint8_t>(v, u) = mask.at(u, v) ? 255 : 0;
  return mat;
}

template <class T>
void check_size(const Image<T>& image, const std::string& path) {
  if (image.width <= 0 || image.height <= 0 ||
      image.data.size() != static_cast<std::size_t>(image.width) * image.height)
    throw InputError(path + ": cannot write an empty or inconsistent image");
}

}  // namespace

void write_depth_png_mm(const std::string& path, const DepthImage& depth) {
  check_size(depth, path);
  cv::Mat mat(depth.height, depth.width, CV_16UC1);
  for (int v = 0; v < depth.height; ++v)
    for (int u = 0; u < depth.width; ++u) {
      const double mm = std::round(static_cast<double>(depth.at(u, v)) * 1000.0);
      mat.at<std::uint16_t>(v, u) =
          std::isfinite(mm) && mm > 0 && mm <= 65535 ? static_cast<std::uint16_t>(mm) : 0;
    }
  write_png(path, mat);
}

DepthImage read_depth_png_mm(const std::string& path) {
  const cv::Mat mat = read_png(path, cv::IMREAD_UNCHANGED);
  if (mat.depth() != CV_16U || mat.channels() != 1)
    throw InputError(path + ": expected a 16-bit single-channel depth PNG in millimetres, got " +
                     describe(mat));
  DepthImage depth(mat.cols, mat.rows);
  for (int v = 0; v < mat.rows; ++v)
    for (int u = 0; u < mat.cols; ++u)
      depth.at(u, v) = static_cast<float>(mat.at<std::uint16_t>(v, u) * 0.001);
  return depth;
}

void write_instance_png(const std::string& path, const InstanceImage& instance) {
  check_size(instance, path);
  cv::Mat mat(instance.height, instance.width, CV_16UC1);
  for (int v = 0; v < instance.height; ++v)
    for (int u = 0; u < instance.width; ++u) mat.at<std::uint16_t>(v, u) = instance.at(u, v);
  write_png(path, mat);
}

InstanceImage read_instance_png(const std::string& path) {
  const cv::Mat mat = read_png(path, cv::IMREAD_UNCHANGED);
  if ((mat.depth() != CV_16U && mat.depth() != CV_8U) || mat.channels() != 1)
    throw InputError(path + ": expected a single-channel 8- or 16-bit instance PNG, got " +
                     describe(mat));
  InstanceImage out(mat.cols, mat.rows);
  for (int v = 0; v < mat.rows; ++v)
    for (int u = 0; u < mat.cols; ++u)
      out.at(u, v) =
          mat.depth() == CV_16U ? mat.at<std::uint16_t>(v, u) : mat.at<std::uint8_t>(v, u);
  return out;
}

void write_rgb_png(const std::string& path, const RgbImage& rgb) {
  check_size(rgb, path);
  write_png(path, rgb_to_mat(rgb));
}

RgbImage read_rgb_png(const std::string& path) {
  return mat_to_rgb(read_png(path, cv::IMREAD_COLOR), path);
}

Mask read_mask_png(const std::string& path) {
  const cv::Mat mat = read_png(path, cv::IMREAD_UNCHANGED);
  if ((mat.depth() != CV_16U && mat.depth() != CV_8U) || mat.channels() != 1)
    throw InputError(path + ": expected a single-channel 8- or 16-bit mask PNG, got " +
                     describe(mat));
  Mask out(mat.cols, mat.rows);
  for (int v = 0; v < mat.rows; ++v)
    for (int u = 0; u < mat.cols; ++u) {
      const unsigned x =
          mat.depth() == CV_16U ? mat.at<std::uint16_t>(v, u) : mat.at<std::uint8_t>(v, u);
      out.at(u, v) = x != 0 ? 1 : 0;
    }
  return out;
}

void write_mask_png(const std::string& path, const Mask& mask) {
  check_size(mask, path);
  write_png(path, mask_to_mat(mask));
}

std::vector<std::uint8_t> encode_rgb_png(const RgbImage& rgb) { return encode(rgb_to_mat(rgb)); }

RgbImage decode_rgb_image(const std::vector<std::uint8_t>& bytes, const std::string& what) {
  return mat_to_rgb(decode(bytes, cv::IMREAD_COLOR, what), what);
}

std::vector<std::uint8_t> encode_mask_png(const Mask& mask) { return encode(mask_to_mat(mask)); }

DepthImage decode_depth_png(const std::vector<std::uint8_t>& png, double depth_scale,
                            const std::string& what) {
  if (!(std::isfinite(depth_scale) && depth_scale > 0))
    throw InputError(what + ": depth scale must be a positive number of units per metre, got " +
                     std::to_string(depth_scale));
  const cv::Mat mat = decode(png, cv::IMREAD_UNCHANGED, what);
  if (mat.depth() != CV_16U || mat.channels() != 1)
    throw InputError(what + ": expected a 16-bit single-channel depth PNG, got " + describe(mat));
  DepthImage depth(mat.cols, mat.rows);
  const double inv = 1.0 / depth_scale;
  for (int v = 0; v < mat.rows; ++v)
    for (int u = 0; u < mat.cols; ++u)
      depth.at(u, v) = static_cast<float>(mat.at<std::uint16_t>(v, u) * inv);
  return depth;
}

DepthImage read_depth_png(const std::string& path, double depth_scale) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open depth image");
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                        std::istreambuf_iterator<char>());
  return decode_depth_png(bytes, depth_scale, path);
}

Mask decode_mask_png(const std::vector<std::uint8_t>& png, const std::string& what) {
  const cv::Mat mat = decode(png, cv::IMREAD_UNCHANGED, what);
  if ((mat.depth() != CV_16U && mat.depth() != CV_8U) || mat.channels() == 2 || mat.channels() > 4)
    throw InputError(what + ": expected an 8- or 16-bit mask PNG with 1, 3 or 4 channels, got " +
                     describe(mat));
  const int colour_channels = mat.channels() == 1 ? 1 : 3;  // alpha is ignored
  Mask out(mat.cols, mat.rows);
  for (int v = 0; v < mat.rows; ++v)
    for (int u = 0; u < mat.cols; ++u) {
      bool inside = false;
      for (int c = 0; c < colour_channels; ++c) {
        const std::size_t offset = static_cast<std::size_t>(u) * mat.channels() + c;
        inside |= mat.depth() == CV_16U ? mat.ptr<std::uint16_t>(v)[offset] != 0
                                        : mat.ptr<std::uint8_t>(v)[offset] != 0;
      }
      out.at(u, v) = inside ? 1 : 0;
    }
  return out;
}

std::vector<std::uint8_t> encode_depth_png(const DepthImage& depth, double depth_scale) {
  cv::Mat mat(depth.height, depth.width, CV_16UC1);
  for (int v = 0; v < depth.height; ++v)
    for (int u = 0; u < depth.width; ++u) {
      const double units = std::round(static_cast<double>(depth.at(u, v)) * depth_scale);
      mat.at<std::uint16_t>(v, u) = std::isfinite(units) && units > 0 && units <= 65535
                                        ? static_cast<std::uint16_t>(units)
                                        : 0;
    }
  return encode(mat);
}

}  // namespace nbvgrasp::sim
