// libFuzzer target: detection files of recorded frames (<frame>.detections.json plus PNG masks,
// read by the `files` detector). The input is the JSON text, optionally followed by a line
// "--mask.png--" and the bytes of a mask image that the JSON may name as "mask.png"; the folder
// also holds a valid 8x6 mask "good.png".

#include <cstdint>
#include <cstring>
#include <string>

#include "fuzz_util.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/perception/detector.hpp"

namespace {

// An 8x6 8-bit grey PNG, left half set (written with OpenCV once, embedded to keep the target
// self-contained).
const std::uint8_t kGoodPng[] = {
#include "good_mask_png.inc"
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace nbvgrasp;
  static const bool once = [] {
    fuzz::write_input("good.png", kGoodPng, sizeof(kGoodPng));
    return true;
  }();
  (void)once;
  static const char kSeparator[] = "\n--mask.png--\n";
  const std::size_t sep_len = std::strlen(kSeparator);
  std::size_t json_size = size;
  for (std::size_t i = 0; i + sep_len <= size; ++i)
    if (std::memcmp(data + i, kSeparator, sep_len) == 0) {
      json_size = i;
      break;
    }
  if (json_size < size) {
    fuzz::write_input("mask.png", data + json_size + sep_len, size - json_size - sep_len);
  } else {
    fuzz::write_input("mask.png", nullptr, 0);
  }
  const std::string path = fuzz::write_input("frame.detections.json", data, json_size);
  for (const auto& [w, h] : {std::pair<int, int>{8, 6}, std::pair<int, int>{0, 0}}) {
    try {
      const auto detections = perception::read_detections_file(path, w, h);
      for (const auto& d : detections) {
        fuzz::require(!d.class_name.empty(), "non-empty class");
        fuzz::require(d.confidence >= 0.0 && d.confidence <= 1.0, "confidence in [0, 1]");
        fuzz::require(d.mask.data.size() == static_cast<std::size_t>(d.mask.width) * d.mask.height,
                      "mask size");
        if (w > 0) fuzz::require(d.mask.width == w && d.mask.height == h, "mask is the depth size");
      }
    } catch (const Error&) {
    }
  }
  return 0;
}
