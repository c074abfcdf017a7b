#include "nbvgrasp/loop/map_pictures.hpp"

#include <cstdint>
#include <filesystem>

#include "nbvgrasp/core/mesh_io.hpp"
#include "nbvgrasp/sim/image_io.hpp"

namespace nbvgrasp::loop {

RgbImage strip_tile(const RgbImage& rgb, const std::vector<perception::Detection>& detections,
                    double tau_p) {
  RgbImage tile(rgb.width / 2, rgb.height / 2);
  for (int v = 0; v < tile.height; ++v)
    for (int u = 0; u < tile.width; ++u) {
      Rgb c = rgb.at(2 * u, 2 * v);
      for (const auto& d : detections)
        if (d.confidence >= tau_p && d.mask.at(2 * u, 2 * v))
          c = Rgb{static_cast<std::uint8_t>(c[0] / 2), static_cast<std::uint8_t>(127 + c[1] / 2),
                  static_cast<std::uint8_t>(c[2] / 2)};
      tile.at(u, v) = c;
    }
  return tile;
}

void write_map_pictures(const std::string& dir, const MapPictures& p) {
  const auto path = [&dir](const std::string& name) {
    return (std::filesystem::path(dir) / name).string();
  };
  p.tsdf->write_surface_ply(path("map_surface.ply"));
  p.tsdf->write_point_cloud_ply(path("map_points.ply"));
  p.tsdf->write_npy(path("map"));
  p.semantic->write_ply(path("semantic_voxels.ply"));
  p.semantic->write_npy(path("semantic"));
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Matrix<std::uint8_t, 3, 1>> colors;
  for (const Pose& T : p.candidates) {
    points.push_back(T.translation());
    colors.emplace_back(150, 150, 150);
  }
  for (const Pose& T : p.views) {
    points.push_back(T.translation());
    colors.emplace_back(255, 40, 40);
  }
  write_point_cloud_ply(path("views.ply"), points, colors);
  if (p.grasp) {
    // The grasp as points along its fingers and approach: a marker any 3D viewer shows.
    const Pose& T = p.grasp->pose;
    const double width = p.grasp->width;
    std::vector<Eigen::Vector3d> g;
    std::vector<Eigen::Matrix<std::uint8_t, 3, 1>> gc;
    for (int side : {-1, 1})
      for (int k = 0; k <= 20; ++k) {
        g.push_back(T * Eigen::Vector3d(0, side * width / 2, -0.05 + 0.05 * k / 20.0));
        gc.emplace_back(40, 220, 40);
      }
    for (int k = 0; k <= 20; ++k) {
      g.push_back(T * Eigen::Vector3d(0, 0, -0.05 - 0.05 * k / 20.0));
      gc.emplace_back(40, 220, 40);
    }
    write_point_cloud_ply(path("grasp.ply"), g, gc);
  }
  if (!p.strip_tiles.empty()) {
    const int w = p.strip_tiles.front().width, h = p.strip_tiles.front().height;
    RgbImage strip(w * static_cast<int>(p.strip_tiles.size()), h);
    for (std::size_t i = 0; i < p.strip_tiles.size(); ++i)
      for (int v = 0; v < h; ++v)
        for (int u = 0; u < w; ++u)
          strip.at(static_cast<int>(i) * w + u, v) = p.strip_tiles[i].at(u, v);
    sim::write_rgb_png(path("strip.png"), strip);
  }
}

}  // namespace nbvgrasp::loop
