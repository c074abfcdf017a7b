#pragma once

// Helpers shared by the grasp-data generator (grasp_data.cpp) and its feature recomputation
// (grasp_data_features.cpp); not installed.

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/experiment/grasp_data.hpp"
#include "nbvgrasp/grasp/learned_detector.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp {
class ObjectCatalog;
}

namespace nbvgrasp::experiment::detail {

/// A pose as the label lines write it: [x, y, z, qx, qy, qz, qw].
nlohmann::json pose_array(const Pose& T);

/// Poses as the label lines' "views" field writes them.
nlohmann::json views_array(const std::vector<Pose>& views);

/// The dataset.json the generator writes: format, version and this build's feature names.
nlohmann::json dataset_manifest();

/// The views a scene's labels fuse: the trial's (spec.views_from) or random views on the
/// hemisphere seeded by the scene.
std::vector<Pose> label_views(const GraspDataSpec& spec, const std::string& scene,
                              std::uint64_t seed);

/// The map a label's candidates come from: the views rendered (depth) and fused as a trial fuses
/// them.
perception::TsdfVolume fuse_label_views(const sim::Scene& scene, const ObjectCatalog& catalog,
                                        const Config& config, const std::vector<Pose>& views);

}  // namespace nbvgrasp::experiment::detail
