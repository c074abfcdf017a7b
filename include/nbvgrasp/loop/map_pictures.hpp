#pragma once

// The pictures of a finished trial or replay (docs/REPLAY.md, "Output"): the map as PLY and NumPy
// files, the candidate and visited views, the executed grasp as a marker, and the strip of tick
// images (the paper's Fig. 7).

#include <optional>
#include <string>
#include <vector>

#include "nbvgrasp/core/geometry.hpp"
#include "nbvgrasp/core/image.hpp"
#include "nbvgrasp/perception/detector.hpp"
#include "nbvgrasp/perception/semantic_grid.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"

namespace nbvgrasp::loop {

/// One tile of the strip: `rgb` at half size, the pixels of every detection with confidence >=
/// tau_p tinted green.
RgbImage strip_tile(const RgbImage& rgb, const std::vector<perception::Detection>& detections,
                    double tau_p);

/// The executed (or decided) grasp: its pose and finger opening.
struct PictureGrasp {
  Pose pose = Pose::Identity();
  double width = 0.0;
};

/// What write_map_pictures writes.
struct MapPictures {
  const perception::TsdfVolume* tsdf = nullptr;
  const perception::SemanticGrid* semantic = nullptr;
  std::vector<Pose> candidates;  ///< candidate camera poses (grey points of views.ply)
  std::vector<Pose> views;       ///< visited (tick) camera poses (red points)
  std::optional<PictureGrasp> grasp;
  std::vector<RgbImage> strip_tiles;  ///< one per tick, all of one size
};

/// Writes map_surface.ply, map_points.ply, map_*.npy, semantic_voxels.ply, semantic_*.npy,
/// views.ply, grasp.ply (with a grasp) and strip.png (with tiles) into the existing folder `dir`.
void write_map_pictures(const std::string& dir, const MapPictures& pictures);

}  // namespace nbvgrasp::loop
