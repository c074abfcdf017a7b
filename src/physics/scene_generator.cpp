#include "nbvgrasp/physics/scene_generator.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/rng.hpp"
#include "nbvgrasp/eval/ground_truth.hpp"
#include "nbvgrasp/eval/visibility.hpp"
#include "nbvgrasp/physics/physics_backend.hpp"

namespace nbvgrasp::sim {
namespace {

std::string fmt(double x, int precision = 3) {
  std::ostringstream os;
  os.precision(precision);
  os << x;
  return os.str();
}

// Uniformly distributed rotation (Shoemake's method).
Eigen::Matrix3d random_rotation(Rng& rng) {
  const double u1 = uniform(rng), u2 = uniform(rng), u3 = uniform(rng);
  const double a = std::sqrt(1.0 - u1), b = std::sqrt(u1);
  const Eigen::Quaterniond q(b * std::cos(2 * M_PI * u3), a * std::sin(2 * M_PI * u2),
                             a * std::cos(2 * M_PI * u2), b * std::sin(2 * M_PI * u3));
  return q.normalized().toRotationMatrix();
}

// The 8 corners of an object's bounding box, posed.
std::array<Eigen::Vector3d, 8> box_corners(const ObjectInfo& info, const Pose& T) {
  std::array<Eigen::Vector3d, 8> c;
  for (int i = 0; i < 8; ++i)
    c[i] = T * Eigen::Vector3d((i & 1) ? info.bbox_max.x() : info.bbox_min.x(),
                               (i & 2) ? info.bbox_max.y() : info.bbox_min.y(),
                               (i & 4) ? info.bbox_max.z() : info.bbox_min.z());
  return c;
}

Aabb world_box(const ObjectInfo& info, const Pose& T) {
  Aabb box;
  for (const auto& c : box_corners(info, T)) box.extend(c);
  return box;
}

// Oriented rectangle in the xy-plane: centre, unit axes, half sizes.
struct Footprint {
  Eigen::Vector2d center;
  Eigen::Vector2d axis[2];
  double half[2];
};

bool overlap(const Footprint& a, const Footprint& b) {
  // Separating axis theorem over the four edge normals.
  const Eigen::Vector2d d = b.center - a.center;
  for (const Footprint* f : {&a, &b})
    for (int k = 0; k < 2; ++k) {
      const Eigen::Vector2d& n = f->axis[k];
      const double ra =
          a.half[0] * std::abs(a.axis[0].dot(n)) + a.half[1] * std::abs(a.axis[1].dot(n));
      const double rb =
          b.half[0] * std::abs(b.axis[0].dot(n)) + b.half[1] * std::abs(b.axis[1].dot(n));
      if (std::abs(d.dot(n)) > ra + rb) return false;
    }
  return true;
}

bool inside_workspace_xy(const Eigen::Vector3d& p, const WorkspaceConfig& w) {
  return p.x() >= w.origin.x() && p.x() <= w.origin.x() + w.size && p.y() >= w.origin.y() &&
         p.y() <= w.origin.y() + w.size;
}

}  // namespace

double initial_view_occlusion(const Scene& scene, const ObjectCatalog& catalog,
                              const Config& config, int target, int samples, std::uint64_t seed,
                              eval::MeshQueryCache* cache) {
  std::vector<eval::PosedMesh> posed;
  for (const auto& o : scene.objects)
    posed.push_back({&catalog.render_mesh(o.id), o.T_world_object});
  const eval::SceneGeometry geometry(posed, true, 0.0, cache);
  const Pose camera = hemisphere_view(config.workspace.center(), config.planner.hemisphere_radius,
                                      deg_to_rad(config.planner.initial_azimuth_deg),
                                      deg_to_rad(config.planner.initial_elevation_deg));
  eval::VisibilityOptions vo;
  vo.samples = samples;
  vo.near = config.camera.near;
  vo.far = config.camera.far;
  Rng rng = make_rng(seed, "occlusion-" + std::to_string(target));
  return eval::target_visibility(geometry, target, camera, config.camera.intrinsics, rng, vo)
      .occluded_fraction();
}

SceneGenerator::SceneGenerator(const ObjectCatalog& catalog, Config config,
                               SceneGeneratorOptions options)
    : catalog_(catalog),
      config_(std::move(config)),
      options_(std::move(options)),
      cache_(std::make_unique<eval::MeshQueryCache>()) {
  if (options_.kind != "packed" && options_.kind != "pile")
    throw InputError("scene generation: unknown kind '" + options_.kind +
                     "'; expected packed or pile");
  if (options_.min_objects < 1 || options_.max_objects < options_.min_objects)
    throw InputError("scene generation: object counts must satisfy 1 <= min (" +
                     std::to_string(options_.min_objects) + ") <= max (" +
                     std::to_string(options_.max_objects) + ")");
  if (!(options_.min_occlusion >= 0.0 && options_.min_occlusion <= 1.0) ||
      options_.occlusion_samples < 1 || options_.max_attempts < 1)
    throw InputError(
        "scene generation: min_occlusion must be in [0, 1], occlusion_samples and max_attempts >= "
        "1");
  if (options_.object_ids.empty()) {
    for (const auto& id : catalog_.ids())
      if (catalog_.get(id).extents().maxCoeff() <= options_.max_object_extent) pool_.push_back(id);
  } else {
    for (const auto& id : options_.object_ids)
      catalog_.get(id);  // throws NotFoundError listing the ids
    pool_ = options_.object_ids;
  }
  if (static_cast<int>(pool_.size()) < options_.max_objects)
    throw InputError("scene generation: the object pool has " + std::to_string(pool_.size()) +
                     " objects, fewer than max_objects = " + std::to_string(options_.max_objects));
  config_.validate();
}

SceneGenerator::~SceneGenerator() = default;

GeneratedScene SceneGenerator::generate(std::uint64_t seed) const {
  Rng rng = make_rng(seed, "scene");
  const WorkspaceConfig& W = config_.workspace;
  const Eigen::Vector3d c = W.center();
  const double margin = 0.01;
  GeneratedScene result;

  for (int attempt = 1; attempt <= options_.max_attempts; ++attempt) {
    result.attempts = attempt;
    auto reject = [&](const std::string& why) {
      result.rejections.push_back("attempt " + std::to_string(attempt) + ": " + why);
    };

    // Draw the objects (without replacement).
    const int n = options_.min_objects + static_cast<int>(uniform_index(
                                             rng, options_.max_objects - options_.min_objects + 1));
    std::vector<std::string> pool = pool_;
    std::vector<std::string> chosen;
    for (int i = 0; i < n; ++i) {
      const std::size_t k = uniform_index(rng, pool.size());
      chosen.push_back(pool[k]);
      pool.erase(pool.begin() + static_cast<std::ptrdiff_t>(k));
    }

    Scene scene;
    scene.seed = seed;
    scene.name = options_.kind + "-" + std::to_string(seed);
    if (options_.kind == "packed") {
      std::vector<Footprint> placed;
      for (const auto& id : chosen) {
        const ObjectInfo& info = catalog_.get(id);
        for (int tries = 0; tries < 50; ++tries) {
          const double yaw = uniform(rng, 0.0, 2 * M_PI);
          Pose T = Pose::Identity();
          T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
          // Footprint extent around the object origin.
          const Aabb local = world_box(info, T);
          const double x_lo = W.origin.x() + margin - local.min.x(),
                       x_hi = W.origin.x() + W.size - margin - local.max.x();
          const double y_lo = W.origin.y() + margin - local.min.y(),
                       y_hi = W.origin.y() + W.size - margin - local.max.y();
          if (x_lo > x_hi || y_lo > y_hi) break;  // does not fit at this yaw or any
          T.translation() = Eigen::Vector3d(uniform(rng, x_lo, x_hi), uniform(rng, y_lo, y_hi),
                                            -info.bbox_min.z() + 0.001);
          Footprint f;
          const Eigen::Vector3d mid = T * (0.5 * (info.bbox_min + info.bbox_max));
          f.center = mid.head<2>();
          f.axis[0] = T.linear().col(0).head<2>();
          f.axis[1] = T.linear().col(1).head<2>();
          f.half[0] = 0.5 * info.extents().x() + 0.5 * options_.placement_clearance;
          f.half[1] = 0.5 * info.extents().y() + 0.5 * options_.placement_clearance;
          if (std::any_of(placed.begin(), placed.end(),
                          [&](const Footprint& o) { return overlap(f, o); }))
            continue;
          placed.push_back(f);
          scene.objects.push_back({id, T});
          break;
        }
      }
    } else {
      // Pile: random orientations above the centre, each raised until its box clears the ones
      // below.
      std::vector<Aabb> boxes;
      for (const auto& id : chosen) {
        const ObjectInfo& info = catalog_.get(id);
        Pose T = Pose::Identity();
        T.linear() = random_rotation(rng);
        T.translation() = Eigen::Vector3d(c.x() + uniform(rng, -0.06, 0.06),
                                          c.y() + uniform(rng, -0.06, 0.06), 0.0);
        Aabb box = world_box(info, T);
        double z = 0.002 - box.min.z();
        for (const Aabb& o : boxes) {
          const bool xy = box.min.x() <= o.max.x() && o.min.x() <= box.max.x() &&
                          box.min.y() <= o.max.y() && o.min.y() <= box.max.y();
          if (xy) z = std::max(z, o.max.z() + 0.005 - box.min.z());
        }
        T.translation().z() = z;
        boxes.push_back(world_box(info, T));
        scene.objects.push_back({id, T});
      }
    }
    if (static_cast<int>(scene.objects.size()) < options_.min_objects) {
      reject("only " + std::to_string(scene.objects.size()) + " of " + std::to_string(n) +
             " objects could be placed");
      continue;
    }

    // Settle.
    BackendSetup setup;
    setup.scene = &scene;
    setup.catalog = &catalog_;
    setup.physics = config_.physics;
    auto backend = make_backend(options_.backend, setup);
    const double chunk = 0.05;
    int calm = 0;
    bool rest = false;
    try {
      while (backend->time() < config_.physics.settle_time - 1e-9) {
        backend->step(chunk);
        bool still = true;
        for (int i = 0; i < backend->num_objects() && still; ++i) {
          const BodyHandle h = backend->object_body(i);
          still = backend->body_linear_velocity(h).norm() < options_.rest_speed &&
                  backend->body_angular_velocity(h).norm() < options_.rest_angular_speed;
        }
        calm = still ? calm + 1 : 0;
        if (calm >= 2) {
          rest = true;
          break;
        }
      }
    } catch (const PhysicsError& e) {
      reject(std::string("physics error while settling: ") + e.what());
      continue;
    }
    if (!rest) {
      reject("not at rest after " + fmt(config_.physics.settle_time) + " s");
      continue;
    }
    const double settle_time = backend->time();
    // Resting objects may sleep, and a sleeping pair lists no contact: one awake step lists them
    // all.
    backend->wake_objects();
    backend->step(config_.physics.time_step);

    // Keep the objects that stayed in W; one that left must not lean on the others.
    Scene settled = scene;
    settled.objects.clear();
    std::string problem;
    for (int i = 0; i < backend->num_objects(); ++i) {
      const Pose T = backend->object_pose(i);
      if (inside_workspace_xy(T.translation(), W)) {
        settled.objects.push_back({scene.objects[i].id, T});
        continue;
      }
      for (BodyHandle h : touching(backend->contacts(), backend->object_body(i)))
        if (h != backend->table_body())
          problem = scene.objects[i].id + " left W while touching " + backend->bodies()[h].name;
    }
    if (!problem.empty()) {
      reject(problem);
      continue;
    }
    if (static_cast<int>(settled.objects.size()) < options_.min_objects) {
      reject(std::to_string(settled.objects.size()) + " objects stayed in W, fewer than " +
             std::to_string(options_.min_objects));
      continue;
    }

    // Target: uniformly among the graspable objects occluded enough from the initial view.
    std::vector<int> candidates;
    std::vector<double> occlusion(settled.objects.size(), 0.0);
    double best = 0.0;
    for (std::size_t i = 0; i < settled.objects.size(); ++i) {
      if (!catalog_.get(settled.objects[i].id).graspable) continue;
      occlusion[i] = initial_view_occlusion(settled, catalog_, config_, static_cast<int>(i),
                                            options_.occlusion_samples, seed, cache_.get());
      best = std::max(best, occlusion[i]);
      if (occlusion[i] >= options_.min_occlusion) candidates.push_back(static_cast<int>(i));
    }
    if (candidates.empty()) {
      reject("no graspable object is occluded by at least " + fmt(options_.min_occlusion) +
             " from the initial view (best " + fmt(best) + ")");
      continue;
    }
    const int target = candidates[uniform_index(rng, candidates.size())];
    settled.target_index = target;
    settled.target_class = catalog_.get(settled.objects[target].id).class_name;
    settled.occlusion = occlusion[target];
    validate_scene(settled, catalog_, settled.name);
    result.scene = std::move(settled);
    result.settle_time = settle_time;
    return result;
  }
  std::string why;
  for (std::size_t i = result.rejections.size() > 5 ? result.rejections.size() - 5 : 0;
       i < result.rejections.size(); ++i)
    why += "; " + result.rejections[i];
  throw InfeasibleError("scene generation (seed " + std::to_string(seed) + ", " + options_.kind +
                        "): no scene accepted in " + std::to_string(options_.max_attempts) +
                        " attempts" + why);
}

}  // namespace nbvgrasp::sim
