#include "nbvgrasp/sim/image_io.hpp"

#include <cmath>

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
  cv::Mat mat(rgb.height, rgb.width, CV_8UC3);
  for (int v = 0; v < rgb.height; ++v)
    for (int u = 0; u < rgb.width; ++u) {
      const Rgb& c = rgb.at(u, v);
      mat.at<cv::Vec3b>(v, u) = cv::Vec3b(c[2], c[1], c[0]);  // OpenCV stores BGR
    }
  write_png(path, mat);
}

RgbImage read_rgb_png(const std::string& path) {
  const cv::Mat mat = read_png(path, cv::IMREAD_COLOR);
  if (mat.depth() != CV_8U || mat.channels() != 3)
    throw InputError(path + ": expected an 8-bit colour image, got " + describe(mat));
  RgbImage out(mat.cols, mat.rows);
  for (int v = 0; v < mat.rows; ++v)
    for (int u = 0; u < mat.cols; ++u) {
      const cv::Vec3b c = mat.at<cv::Vec3b>(v, u);
      out.at(u, v) = {c[2], c[1], c[0]};
    }
  return out;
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
  cv::Mat mat(mask.height, mask.width, CV_8UC1);
  for (int v = 0; v < mask.height; ++v)
    for (int u = 0; u < mask.width; ++u) mat.at<std::uint8_t>(v, u) = mask.at(u, v) ? 255 : 0;
  write_png(path, mat);
}

}  // namespace nbvgrasp::sim
