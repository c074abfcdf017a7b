#include "nbvgrasp/grasp/grasp_detector.hpp"

#include <algorithm>
#include <memory>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/core/registry.hpp"
#include "nbvgrasp/grasp/antipodal_detector.hpp"
#include "nbvgrasp/grasp/grasp_quality_model.hpp"
#include "nbvgrasp/grasp/learned_detector.hpp"
#include "nbvgrasp/grasp/vgn_detector.hpp"

namespace nbvgrasp::grasp {
namespace {

Registry<GraspDetectorFactory>& registry() {
  static Registry<GraspDetectorFactory> r;  // constructed on first use, registers nothing itself
  return r;
}

}  // namespace

std::vector<Grasp> GraspDetector::detect_in(const perception::TsdfVolume& tsdf,
                                            const Aabb& region) {
  return keep_in_region(detect(tsdf), region);
}

std::vector<Grasp> GraspDetector::keep_in_region(std::vector<Grasp> grasps, const Aabb& region) {
  grasps.erase(std::remove_if(grasps.begin(), grasps.end(),
                              [&](const Grasp& g) { return !region.contains(g.position()); }),
               grasps.end());
  return grasps;
}

void register_grasp_detector(const std::string& name, GraspDetectorFactory factory) {
  if (name.empty()) throw InputError("register_grasp_detector: the name must not be empty");
  if (!factory) throw InputError("register_grasp_detector: no factory given for '" + name + "'");
  registry().add(name, std::move(factory));
}

void register_builtin_grasp_detectors() {
  register_grasp_detector("antipodal",
                          [](const GraspConfig& config) -> std::unique_ptr<GraspDetector> {
                            return std::make_unique<AntipodalDetector>(config);
                          });
  register_grasp_detector(
      "learned", [](const GraspConfig& config) -> std::unique_ptr<GraspDetector> {
        const std::string path = config.quality_model.empty()
                                     ? default_data_dir() + "/models/grasp_quality_ode.json"
                                     : config.quality_model;
        return std::make_unique<LearnedDetector>(learned_detector_options(config),
                                                 load_shared_grasp_quality_model(path));
      });
  // Only a build with LibTorch can run VGN; elsewhere asking for it explains why it is missing.
  if (vgn_available())
    register_grasp_detector("vgn", [](const GraspConfig& config) -> std::unique_ptr<GraspDetector> {
      return std::make_unique<VgnDetector>(config);
    });
}

std::vector<std::string> grasp_detector_names() { return registry().names(); }

std::unique_ptr<GraspDetector> make_grasp_detector(const std::string& name,
                                                   const GraspConfig& config) {
  const GraspDetectorFactory factory = registry().find(name);
  if (!factory) {
    std::string known = registry().joined_names();
    if (known.empty()) known = "none (call register_builtin_grasp_detectors() first)";
    std::string hint;
    if (name == "vgn" && !vgn_available())
      hint =
          "; 'vgn' needs LibTorch: install libtorch-dev (scripts/install-deps.sh) and "
          "reconfigure with -DNBVGRASP_WITH_TORCH=ON";
    throw NotFoundError("unknown grasp detector '" + name +
                        "' (grasp.detector); registered: " + known + hint);
  }
  return factory(config);
}

}  // namespace nbvgrasp::grasp
