#pragma once

#include <string>
#include <vector>

#include "nbvgrasp/core/camera.hpp"
#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/image.hpp"

namespace nbvgrasp::perception {

/// Instance label convention of the renderer's InstanceImage.
constexpr std::uint16_t kBackgroundLabel = 0;
constexpr std::uint16_t kTableLabel = 1;
/// Label of scene object i is kFirstObjectLabel + i.
constexpr std::uint16_t kFirstObjectLabel = 2;

/// One camera frame as the perception pipeline sees it.
struct Observation {
  DepthImage depth;        ///< metres along the optical axis, 0 = no return
  RgbImage rgb;            ///< may be empty
  InstanceImage instance;  ///< simulation only; may be empty
  std::vector<std::string>
      instance_classes;  ///< class name per instance label (index = label), sim only
  PinholeIntrinsics intrinsics;
  Pose T_world_camera = Pose::Identity();
  /// Recorded data only: path of the frame without extension; the `files` detector reads
  /// <frame_path>.detections.json. Empty in simulation.
  std::string frame_path;
};

}  // namespace nbvgrasp::perception
