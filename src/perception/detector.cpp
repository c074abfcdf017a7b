#include "nbvgrasp/perception/detector.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/registry.hpp"
#include "nbvgrasp/core/rng.hpp"

namespace nbvgrasp::perception {

namespace {

Registry<DetectorFactory>& registry() {
  static Registry<DetectorFactory> r;
  return r;
}

// Instance image checks shared by the simulation detectors: an image of the depth image's size, and
// a class for every object label up to `top`, the largest label in it.
void check_instance_labels(const Observation& obs, const std::string& who, std::size_t top) {
  if (obs.instance.empty())
    throw InputError(who +
                     " detector: the observation has no instance image (it needs simulation ground "
                     "truth; use the `files` detector on recorded data)");
  if (!obs.depth.empty() &&
      (obs.instance.width != obs.depth.width || obs.instance.height != obs.depth.height))
    throw InputError(who + " detector: instance image is " + std::to_string(obs.instance.width) +
                     "x" + std::to_string(obs.instance.height) + " but the depth image is " +
                     std::to_string(obs.depth.width) + "x" + std::to_string(obs.depth.height));
  if (top >= kFirstObjectLabel && top >= obs.instance_classes.size())
    throw InputError(who + " detector: instance label " + std::to_string(top) +
                     " has no entry in instance_classes (size " +
                     std::to_string(obs.instance_classes.size()) + ")");
}

std::uint16_t max_label(const InstanceImage& instance) {
  std::uint16_t top = 0;
  for (std::uint16_t l : instance.data) top = std::max(top, l);
  return top;
}

/// Ground truth: every visible object of the prompted class, confidence 1. Only the prompted
/// class's labels are looked at: one pass per such instance, no histogram of the whole image.
class OracleDetector : public Detector {
 public:
  std::vector<Detection> detect(const Observation& obs, const std::string& prompt) override {
    const std::uint16_t top = max_label(obs.instance);
    check_instance_labels(obs, "oracle", top);
    std::vector<Detection> out;
    for (std::uint16_t label = kFirstObjectLabel; label <= top; ++label) {
      if (obs.instance_classes[label] != prompt) continue;
      if (std::find(obs.instance.data.begin(), obs.instance.data.end(), label) ==
          obs.instance.data.end())
        continue;
      Mask mask = instance_mask(obs.instance, label);
      out.push_back({prompt, 1.0, std::move(mask)});
    }
    return out;
  }
  std::string name() const override { return "oracle"; }
};

void require(bool ok, const std::string& key, double value, const std::string& expected) {
  if (!ok)
    throw ConfigError("detector." + key + " = " + std::to_string(value) + ": expected " + expected);
}

/// Oracle masks with a seeded confidence/miss/false-positive model (docs/PERCEPTION.md).
class NoisyDetector : public Detector {
 public:
  NoisyDetector(const DetectorConfig& c, std::uint64_t seed)
      : c_(c), rng_(make_rng(seed, "detector")) {
    require(c.min_visible_pixels >= 0, "min_visible_pixels", c.min_visible_pixels, ">= 0");
    require(std::isfinite(c.full_confidence_pixels) && c.full_confidence_pixels > 0,
            "full_confidence_pixels", c.full_confidence_pixels, "> 0");
    require(std::isfinite(c.confidence_noise) && c.confidence_noise >= 0, "confidence_noise",
            c.confidence_noise, ">= 0");
    require(c.false_positive_rate >= 0 && c.false_positive_rate <= 1, "false_positive_rate",
            c.false_positive_rate, "a probability in [0, 1]");
    require(std::isfinite(c.false_positive_confidence), "false_positive_confidence",
            c.false_positive_confidence, "a finite number");
    require(std::isfinite(c.false_positive_spread) && c.false_positive_spread >= 0,
            "false_positive_spread", c.false_positive_spread, ">= 0");
  }

  std::vector<Detection> detect(const Observation& obs, const std::string& prompt) override {
    const std::vector<std::size_t> counts = instance_pixel_counts(obs.instance);
    check_instance_labels(obs, "noisy", counts.empty() ? 0 : counts.size() - 1);
    std::vector<Detection> out;
    for (std::size_t label = kFirstObjectLabel; label < counts.size(); ++label) {
      const std::size_t visible = counts[label];
      if (visible == 0 || visible < static_cast<std::size_t>(c_.min_visible_pixels)) continue;
      double confidence;
      if (obs.instance_classes[label] == prompt) {
        const double fraction =
            std::min(1.0, static_cast<double>(visible) / c_.full_confidence_pixels);
        confidence = std::sqrt(fraction) + normal(rng_, 0.0, c_.confidence_noise);
      } else {
        if (!(uniform(rng_) < c_.false_positive_rate)) continue;
        confidence = normal(rng_, c_.false_positive_confidence, c_.false_positive_spread);
      }
      out.push_back({prompt, std::clamp(confidence, 0.0, 1.0),
                     instance_mask(obs.instance, static_cast<std::uint16_t>(label))});
    }
    return out;
  }
  std::string name() const override { return "noisy"; }

 private:
  DetectorConfig c_;
  Rng rng_;
};

/// Detections written by an external detector next to each recorded frame.
class FilesDetector : public Detector {
 public:
  std::vector<Detection> detect(const Observation& obs, const std::string& prompt) override {
    if (obs.frame_path.empty())
      throw InputError(
          "files detector: the observation has no frame_path (it reads "
          "<frame_path>.detections.json of recorded frames)");
    const std::string path = obs.frame_path + ".detections.json";
    std::vector<Detection> all = read_detections_file(path, obs.depth.width, obs.depth.height);
    std::vector<Detection> out;
    for (Detection& d : all)
      if (d.class_name == prompt) out.push_back(std::move(d));
    return out;
  }
  std::string name() const override { return "files"; }
};

// Largest mask accepted (the largest camera image of the configuration, 8192 x 8192).
constexpr std::uint64_t kMaxMaskPixels = 8192ull * 8192ull;

// Checks the PNG signature and the IHDR size before decoding, so that a wrong file type or a header
// announcing a huge image is rejected without handing it to a decoder or allocating the image.
void check_png_header(const std::string& file, const std::string& where, int width, int height) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(where + ": cannot read mask image '" + file + "'");
  unsigned char h[24] = {};
  in.read(reinterpret_cast<char*>(h), sizeof(h));
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (in.gcount() != static_cast<std::streamsize>(sizeof(h)) ||
      std::memcmp(h, kSignature, 8) != 0 || std::memcmp(h + 12, "IHDR", 4) != 0)
    throw InputError(where + ": mask image '" + file + "' is not a PNG file");
  auto be32 = [&](int at) {
    return (std::uint64_t{h[at]} << 24) | (std::uint64_t{h[at + 1]} << 16) |
           (std::uint64_t{h[at + 2]} << 8) | std::uint64_t{h[at + 3]};
  };
  const std::uint64_t w = be32(16), hgt = be32(20);
  if (width > 0 && height > 0 &&
      (w != static_cast<std::uint64_t>(width) || hgt != static_cast<std::uint64_t>(height)))
    throw InputError(where + ": mask image '" + file + "' is " + std::to_string(w) + "x" +
                     std::to_string(hgt) + ", expected " + std::to_string(width) + "x" +
                     std::to_string(height) + " (the depth image size)");
  if (w == 0 || hgt == 0 || w * hgt > kMaxMaskPixels)
    throw InputError(where + ": mask image '" + file + "' is " + std::to_string(w) + "x" +
                     std::to_string(hgt) + ", expected at most " + std::to_string(kMaxMaskPixels) +
                     " pixels");
}

Mask read_mask_png(const std::string& file, const std::string& where, int width, int height) {
  check_png_header(file, where, width, height);
  const cv::Mat img = cv::imread(file, cv::IMREAD_UNCHANGED);
  if (img.empty()) throw InputError(where + ": cannot read mask image '" + file + "'");
  if (img.depth() != CV_8U && img.depth() != CV_16U)
    throw InputError(where + ": mask image '" + file + "' must be 8- or 16-bit");
  if (img.channels() != 1 && img.channels() != 3 && img.channels() != 4)
    throw InputError(where + ": mask image '" + file + "' has " + std::to_string(img.channels()) +
                     " channels, expected 1 (grey) or 3/4 (colour)");
  if (width > 0 && height > 0 && (img.cols != width || img.rows != height))
    throw InputError(where + ": mask image '" + file + "' is " + std::to_string(img.cols) + "x" +
                     std::to_string(img.rows) + ", expected " + std::to_string(width) + "x" +
                     std::to_string(height) + " (the depth image size)");
  std::vector<cv::Mat> channels;
  cv::split(img, channels);
  cv::Mat inside = channels[0] != 0;
  for (int c = 1; c < std::min(3, img.channels()); ++c)
    inside |= channels[c] != 0;  // alpha ignored
  Mask mask(img.cols, img.rows, 0);
  for (int v = 0; v < img.rows; ++v) {
    const std::uint8_t* row = inside.ptr<std::uint8_t>(v);
    for (int u = 0; u < img.cols; ++u) mask.at(u, v) = row[u] ? 1 : 0;
  }
  return mask;
}

}  // namespace

std::vector<std::size_t> instance_pixel_counts(const InstanceImage& instance) {
  const std::vector<std::uint16_t>& data = instance.data;
  if (data.empty()) return {};
  // The largest label first (a vectorisable pass), then four interleaved histograms: one counter
  // per pixel in a run of equal labels would wait on the previous increment's store.
  const std::size_t n = static_cast<std::size_t>(max_label(instance)) + 1;
  std::vector<std::uint32_t> h(4 * n, 0);
  std::uint32_t* h0 = h.data();
  std::uint32_t* h1 = h0 + n;
  std::uint32_t* h2 = h1 + n;
  std::uint32_t* h3 = h2 + n;
  const std::size_t size = data.size(), quads = size / 4 * 4;
  for (std::size_t i = 0; i < quads; i += 4) {
    ++h0[data[i]];
    ++h1[data[i + 1]];
    ++h2[data[i + 2]];
    ++h3[data[i + 3]];
  }
  for (std::size_t i = quads; i < size; ++i) ++h0[data[i]];
  std::vector<std::size_t> counts(n);
  for (std::size_t l = 0; l < n; ++l)
    counts[l] = static_cast<std::size_t>(h0[l]) + h1[l] + h2[l] + h3[l];
  return counts;
}

Mask instance_mask(const InstanceImage& instance, std::uint16_t label) {
  Mask m(instance.width, instance.height, 0);
  // Raw pointers: a store through uint8_t may alias anything, so indexing the vectors would reload
  // their data pointers after every byte and keep the loop scalar.
  const std::uint16_t* __restrict in = instance.data.data();
  std::uint8_t* __restrict out = m.data.data();
  const std::size_t n = instance.data.size();
  for (std::size_t i = 0; i < n; ++i) out[i] = in[i] == label ? 1 : 0;
  return m;
}

std::vector<Detection> read_detections_file(const std::string& json_path, int width, int height) {
  std::ifstream in(json_path);
  if (!in)
    throw InputError(json_path +
                     ": cannot open detections file (expected <frame>.detections.json, "
                     "a JSON array; write [] for a frame without detections)");
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw InputError(json_path + ": not valid JSON: " + e.what());
  }
  if (!doc.is_array())
    throw InputError(json_path +
                     ": expected a JSON array of {\"class\", \"confidence\", \"mask\"} objects");
  const std::filesystem::path dir = std::filesystem::path(json_path).parent_path();
  std::vector<Detection> out;
  for (std::size_t i = 0; i < doc.size(); ++i) {
    const nlohmann::json& e = doc[i];
    const std::string where = json_path + ": detection " + std::to_string(i);
    if (!e.is_object()) throw InputError(where + ": expected an object");
    for (const auto& item : e.items())
      if (item.key() != "class" && item.key() != "confidence" && item.key() != "mask")
        throw InputError(where + ": unknown field '" + item.key() +
                         "' (expected class, confidence, mask)");
    if (!e.contains("class") || !e["class"].is_string() || e["class"].get<std::string>().empty())
      throw InputError(where + ": field 'class' must be a non-empty string");
    if (!e.contains("confidence") || !e["confidence"].is_number())
      throw InputError(where + ": field 'confidence' must be a number in [0, 1]");
    const double confidence = e["confidence"].get<double>();
    if (!(confidence >= 0.0 && confidence <= 1.0))
      throw InputError(where + ": field 'confidence' = " + std::to_string(confidence) +
                       ", expected a number in [0, 1]");
    if (!e.contains("mask") || !e["mask"].is_string() || e["mask"].get<std::string>().empty())
      throw InputError(where + ": field 'mask' must be the file name of a PNG mask");
    std::filesystem::path mask_file = e["mask"].get<std::string>();
    if (mask_file.is_relative()) mask_file = dir / mask_file;
    Detection d;
    d.class_name = e["class"].get<std::string>();
    d.confidence = confidence;
    d.mask = read_mask_png(mask_file.string(), where + ": field 'mask'", width, height);
    out.push_back(std::move(d));
  }
  return out;
}

void register_detector(const std::string& name, DetectorFactory factory) {
  registry().add(name, std::move(factory));
}

void register_builtin_detectors() {
  register_detector("oracle", [](const DetectorConfig&, std::uint64_t) {
    return std::make_unique<OracleDetector>();
  });
  register_detector("noisy", [](const DetectorConfig& c, std::uint64_t seed) {
    return std::make_unique<NoisyDetector>(c, seed);
  });
  register_detector("files", [](const DetectorConfig&, std::uint64_t) {
    return std::make_unique<FilesDetector>();
  });
}

std::vector<std::string> detector_names() { return registry().names(); }

std::unique_ptr<Detector> make_detector(const std::string& name, const DetectorConfig& config,
                                        std::uint64_t seed) {
  const DetectorFactory factory = registry().find(name);
  if (!factory) {
    const std::string known = registry().joined_names();
    throw NotFoundError(
        "unknown detector '" + name + "'; known detectors: " +
        (known.empty() ? std::string("none (call register_builtin_detectors())") : known));
  }
  return factory(config, seed);
}

}  // namespace nbvgrasp::perception
