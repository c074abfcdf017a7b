#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::eval {
class MeshQueryCache;
}

namespace nbvgrasp::sim {

struct SceneGeneratorOptions {
  std::string kind =
      "packed";         ///< "packed": upright, random yaw; "pile": random orientation, dropped
  int min_objects = 4;  ///< objects per scene, drawn uniformly in [min, max]
  int max_objects = 8;
  double min_occlusion = 0.7;    ///< the target's occluded surface fraction from the initial view
  int occlusion_samples = 1000;  ///< surface samples of the occlusion test
  int max_attempts = 100;        ///< attempts before generate() gives up (InfeasibleError)
  /// Catalog ids to draw from; empty = every catalog object whose largest extent is at most
  /// max_object_extent (so that it fits W).
  std::vector<std::string> object_ids;
  double max_object_extent = 0.22;
  double rest_speed = 2e-3;            ///< at rest: every object slower than this (m/s) ...
  double rest_angular_speed = 2e-2;    ///< ... and turning slower than this (rad/s)
  double placement_clearance = 0.005;  ///< packed: gap kept between footprints (m)
  std::string backend = "ode";         ///< engine that settles the scene (sim::make_backend)
};

/// An accepted scene and how it was found.
struct GeneratedScene {
  Scene scene;                          ///< settled; occlusion = measured target occlusion
  int attempts = 0;                     ///< attempts made, the accepted one included
  std::vector<std::string> rejections;  ///< why each rejected attempt was rejected
  double settle_time = 0.0;  ///< simulated time the accepted attempt needed to come to rest (s)
};

/// Occluded fraction of object `target`'s surface seen from the initial view (config.planner:
/// azimuth, elevation, radius R_s around the workspace centre; config.camera: intrinsics, near,
/// far), counting samples outside the image, self-occluded and occluded by other objects or the
/// table (eval visibility). Deterministic for a given seed.
double initial_view_occlusion(const Scene& scene, const ObjectCatalog& catalog,
                              const Config& config, int target, int samples, std::uint64_t seed,
                              eval::MeshQueryCache* cache = nullptr);

/// Seeded generator of cluttered table-top scenes (DESIGN section 6): draws 4-8 catalog objects,
/// places them in W (packed: upright, random yaw, collision-free footprints; pile: random
/// orientations, stacked above the workspace centre and dropped), lets the physics engine settle
/// them until at rest, removes objects that rolled out of W, then picks a graspable target among
/// the objects occluded by at least min_occlusion from the initial view. Attempts that fail any
/// step are rejected and the next one is drawn from the same seeded stream, so a seed always gives
/// the same scene. Needs the backend registered (backends::register_builtin_backends()).
class SceneGenerator {
 public:
  /// Throws InputError for bad options (unknown kind, object counts, unknown ids in object_ids).
  SceneGenerator(const ObjectCatalog& catalog, Config config, SceneGeneratorOptions options = {});
  ~SceneGenerator();

  /// Throws InfeasibleError when no attempt is accepted within max_attempts (listing the reasons).
  GeneratedScene generate(std::uint64_t seed) const;

  const SceneGeneratorOptions& options() const { return options_; }
  const std::vector<std::string>& pool() const { return pool_; }

 private:
  const ObjectCatalog& catalog_;
  Config config_;
  SceneGeneratorOptions options_;
  std::vector<std::string> pool_;
  std::unique_ptr<eval::MeshQueryCache> cache_;
};

}  // namespace nbvgrasp::sim
