#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/image.hpp"
#include "nbvgrasp/perception/observation.hpp"

namespace nbvgrasp::perception {

/// One 2D detection of the prompted class: a pixel mask (same size as the depth image, non-zero =
/// inside) with a confidence in [0, 1].
struct Detection {
  std::string class_name;
  double confidence = 0.0;
  Mask mask;
};

/// Open-vocabulary 2D detector + segmenter (the paper's GroundingDINO + SAM): observation and text
/// prompt in, detections out. Detectors do not apply tau_p; SemanticGrid::integrate does.
class Detector {
 public:
  virtual ~Detector() = default;
  virtual std::vector<Detection> detect(const Observation& observation,
                                        const std::string& prompt) = 0;
  virtual std::string name() const = 0;
};

using DetectorFactory =
    std::function<std::unique_ptr<Detector>(const DetectorConfig& config, std::uint64_t seed)>;

/// Registers `oracle`, `noisy` and `files`. Idempotent; call once before make_detector().
void register_builtin_detectors();
/// Adds (or replaces) a detector factory under `name`.
void register_detector(const std::string& name, DetectorFactory factory);
/// Creates a registered detector; unknown names throw NotFoundError listing the known ones.
/// Stochastic detectors draw from make_rng(seed, "detector").
std::unique_ptr<Detector> make_detector(const std::string& name, const DetectorConfig& config,
                                        std::uint64_t seed);
/// Registered names, sorted.
std::vector<std::string> detector_names();

/// Pixel count of every instance label in the image (index = label).
std::vector<std::size_t> instance_pixel_counts(const InstanceImage& instance);
/// Mask of the pixels carrying `label`.
Mask instance_mask(const InstanceImage& instance, std::uint16_t label);

/// Reads one frame's detections written by an external detector (docs/PERCEPTION.md, "files
/// detector"): a JSON array of {"class", "confidence", "mask"} whose mask PNGs are relative to the
/// JSON's folder. Masks must be width x height (when both > 0). Throws InputError naming the file
/// and the field.
std::vector<Detection> read_detections_file(const std::string& json_path, int width = 0,
                                            int height = 0);

}  // namespace nbvgrasp::perception
