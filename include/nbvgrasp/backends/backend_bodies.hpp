#pragma once

#include <array>
#include <string>
#include <vector>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/physics/physics_backend.hpp"
#include "nbvgrasp/robot/panda_model.hpp"

namespace nbvgrasp::backends {

/// The engine-independent part of a physics backend: the table of bodies (infos, and which handles
/// are the table, the objects, the links, the hand and the fingers) and the health state, with the
/// range-checked lookups sim::PhysicsBackend promises. Each engine derives from it and fills the
/// handles while it builds its own bodies, so both engines answer these calls the same way.
class BackendBodies : public sim::PhysicsBackend {
 public:
  bool healthy() const override { return health_.empty(); }
  std::string health_message() const override { return health_; }

  const std::vector<sim::BodyInfo>& bodies() const override { return infos_; }
  int num_objects() const override { return static_cast<int>(object_bodies_.size()); }
  sim::BodyHandle table_body() const override { return table_; }
  sim::BodyHandle object_body(int i) const override {
    if (i < 0 || i >= num_objects())
      throw InputError("object index " + std::to_string(i) + " out of range [0, " +
                       std::to_string(num_objects()) + ")");
    return object_bodies_[i];
  }

  bool has_robot() const override { return model_ != nullptr; }
  sim::BodyHandle link_body(int link) const override {
    require_robot();
    if (link < 1 || link > 7)
      throw InputError("link " + std::to_string(link) + " out of range 1..7");
    return link_bodies_[link - 1];
  }
  sim::BodyHandle hand_body() const override {
    require_robot();
    return hand_;
  }
  sim::BodyHandle finger_body(int f) const override {
    require_robot();
    if (f < 0 || f > 1) throw InputError("finger " + std::to_string(f) + " must be 0 or 1");
    return fingers_[f];
  }

 protected:
  explicit BackendBodies(const robot::PandaModel* model) : model_(model) {}

  void require_robot() const {
    if (!model_) throw InputError("this physics backend was built without a robot");
  }

  const robot::PandaModel* model_ = nullptr;  ///< nullptr: built without a robot
  std::string health_;                        ///< empty while healthy
  std::vector<sim::BodyInfo> infos_;          ///< indexed by handle
  sim::BodyHandle table_ = sim::kNoBody;
  std::vector<sim::BodyHandle> object_bodies_;  ///< indexed by scene object
  std::array<sim::BodyHandle, 7> link_bodies_{};
  sim::BodyHandle hand_ = sim::kNoBody;
  std::array<sim::BodyHandle, 2> fingers_{sim::kNoBody, sim::kNoBody};
};

}  // namespace nbvgrasp::backends
