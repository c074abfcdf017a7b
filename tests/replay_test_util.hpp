#pragma once

// A small rendered RGB-D sequence for the replay and serve tests: the occluded soup can scene seen
// from a few views on the planner's hemisphere, with the oracle detector's masks of the target.

#include <cmath>
#include <string>
#include <vector>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/perception/detector.hpp"
#include "nbvgrasp/replay/recording.hpp"
#include "nbvgrasp/sim/rgbd_renderer.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::test {

struct RenderedSequence {
  std::string target_class;
  PinholeIntrinsics intrinsics;
  std::vector<replay::LoadedFrame> frames;
};

/// `count` views at azimuths spread from the robot side, elevation 40-60 degrees, radius R_s.
inline RenderedSequence render_sequence(int count,
                                        const PinholeIntrinsics& K = PinholeIntrinsics()) {
  const std::string data = NBVGRASP_TEST_DATA_DIR;
  static const ObjectCatalog catalog = ObjectCatalog::load(data + "/objects/catalog.json");
  const sim::Scene scene = sim::load_scene(data + "/scenes/occluded_soup_can.json", catalog);
  const sim::RgbdRenderer renderer(scene, catalog);
  perception::register_builtin_detectors();
  auto oracle = perception::make_detector("oracle", DetectorConfig(), 0);
  std::vector<std::string> classes(perception::kFirstObjectLabel + scene.objects.size(), "");
  classes[perception::kTableLabel] = "table";
  for (std::size_t i = 0; i < scene.objects.size(); ++i)
    classes[perception::kFirstObjectLabel + i] = catalog.get(scene.objects[i].id).class_name;
  RenderedSequence seq;
  seq.target_class = scene.target_class;
  seq.intrinsics = K;
  const Config config;
  for (int i = 0; i < count; ++i) {
    const double az = M_PI + 0.35 * i, el = (40.0 + 5.0 * (i % 4)) * M_PI / 180.0;
    const Pose T =
        hemisphere_view(config.workspace.center(), config.planner.hemisphere_radius, az, el);
    sim::RgbdFrame f = renderer.render(T, K, 0.1, 2.0);
    replay::LoadedFrame lf;
    lf.observation.depth = std::move(f.depth);
    lf.observation.rgb = std::move(f.rgb);
    lf.observation.instance = std::move(f.instance);
    lf.observation.instance_classes = classes;
    lf.observation.intrinsics = K;
    lf.observation.T_world_camera = T;
    lf.detections = oracle->detect(lf.observation, scene.target_class);
    // A detection of another class: replay must ignore it as the prompted detector would.
    if (i == 0)
      lf.detections.push_back(
          {"table", 0.9, perception::instance_mask(lf.observation.instance, 1)});
    // Recorded data has no instance image.
    lf.observation.instance = InstanceImage();
    lf.observation.instance_classes.clear();
    seq.frames.push_back(std::move(lf));
  }
  return seq;
}

/// A config for fast tests: 16 candidates, window 2.
inline Config small_config() {
  Config c;
  c.planner.num_candidates = 16;
  c.grasp.stability_window = 2;
  c.planner.max_views = 6;
  return c;
}

}  // namespace nbvgrasp::test
