#include "nbvgrasp/replay/image_codec.hpp"

#include <array>
#include <cmath>
#include <fstream>
#include <iterator>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::replay {
namespace {

constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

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

std::string describe(const cv::Mat& m) {
  const int depth = m.depth();
  const char* type = depth == CV_8U ? "8-bit" : depth == CV_16U ? "16-bit" : "non-integer";
  return std::string(type) + " with " + std::to_string(m.channels()) + " channel(s)";
}

std::vector<std::uint8_t> encode(const cv::Mat& mat) {
  std::vector<std::uint8_t> out;
  if (!cv::imencode(".png", mat, out)) throw InputError("cannot encode PNG");
  return out;
}

}  // namespace

std::vector<std::uint8_t> decode_base64(const std::string& text, const std::string& what) {
  std::array<int, 256> value;
  value.fill(-1);
  for (int i = 0; i < 64; ++i) value[static_cast<unsigned char>(kAlphabet[i])] = i;
  std::size_t n = text.size();
  while (n > 0 && text[n - 1] == '=') --n;
  if (text.size() - n > 2 || n % 4 == 1)
    throw InputError(what + ": invalid base64 (length " + std::to_string(text.size()) + ")");
  std::vector<std::uint8_t> out;
  out.reserve(n * 3 / 4);
  std::uint32_t acc = 0;
  int bits = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const int v = value[static_cast<unsigned char>(text[i])];
    if (v < 0) throw InputError(what + ": invalid base64 character at offset " + std::to_string(i));
    acc = (acc << 6) | static_cast<std::uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<std::uint8_t>((acc >> bits) & 0xFF));
    }
  }
  return out;
}

std::string encode_base64(const std::vector<std::uint8_t>& bytes) {
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const std::uint32_t b0 = bytes[i];
    const std::uint32_t b1 = i + 1 < bytes.size() ? bytes[i + 1] : 0;
    const std::uint32_t b2 = i + 2 < bytes.size() ? bytes[i + 2] : 0;
    const std::uint32_t triple = (b0 << 16) | (b1 << 8) | b2;
    out += kAlphabet[(triple >> 18) & 63];
    out += kAlphabet[(triple >> 12) & 63];
    out += i + 1 < bytes.size() ? kAlphabet[(triple >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kAlphabet[triple & 63] : '=';
  }
  return out;
}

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

RgbImage decode_rgb_image(const std::vector<std::uint8_t>& bytes, const std::string& what) {
  const cv::Mat mat = decode(bytes, cv::IMREAD_COLOR, what);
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

std::vector<std::uint8_t> encode_mask_png(const Mask& mask) {
  cv::Mat mat(mask.height, mask.width, CV_8UC1);
  for (int v = 0; v < mask.height; ++v)
    for (int u = 0; u < mask.width; ++u) mat.at<std::uint8_t>(v, u) = mask.at(u, v) ? 255 : 0;
  return encode(mat);
}

std::vector<std::uint8_t> encode_rgb_png(const RgbImage& rgb) {
  cv::Mat mat(rgb.height, rgb.width, CV_8UC3);
  for (int v = 0; v < rgb.height; ++v)
    for (int u = 0; u < rgb.width; ++u) {
      const Rgb& c = rgb.at(u, v);
      mat.at<cv::Vec3b>(v, u) = cv::Vec3b(c[2], c[1], c[0]);  // OpenCV stores BGR
    }
  return encode(mat);
}

}  // namespace nbvgrasp::replay
