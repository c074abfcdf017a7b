#include "nbvgrasp/physics/physics_backend.hpp"

#include <algorithm>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/core/registry.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace nbvgrasp::sim {

void ObjectWrenches::add(int i, const Eigen::Vector3d& force, const Eigen::Vector3d& torque) {
  if (!force.allFinite() || !torque.allFinite())
    throw InputError("apply_object_wrench: object " + std::to_string(i) +
                     ": force and torque must be finite");
  auto& w =
      by_object_.try_emplace(i, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()).first->second;
  w.first += force;
  w.second += torque;
}

namespace {

Registry<BackendFactory>& registry() {
  static Registry<BackendFactory> r;
  return r;
}

}  // namespace

const char* to_string(BodyKind kind) {
  switch (kind) {
    case BodyKind::kTable:
      return "table";
    case BodyKind::kObject:
      return "object";
    case BodyKind::kLink:
      return "link";
    case BodyKind::kHand:
      return "hand";
    case BodyKind::kFinger:
      return "finger";
  }
  return "unknown";
}

double contact_force(const std::vector<Contact>& contacts, BodyHandle a, BodyHandle b) {
  const BodyHandle lo = std::min(a, b), hi = std::max(a, b);
  double f = 0.0;
  for (const auto& c : contacts)
    if (c.a == lo && c.b == hi) f += c.normal_force;
  return f;
}

bool in_contact(const std::vector<Contact>& contacts, BodyHandle a, BodyHandle b) {
  const BodyHandle lo = std::min(a, b), hi = std::max(a, b);
  return std::any_of(contacts.begin(), contacts.end(),
                     [&](const Contact& c) { return c.a == lo && c.b == hi; });
}

std::vector<BodyHandle> touching(const std::vector<Contact>& contacts, BodyHandle body) {
  std::vector<BodyHandle> out;
  for (const auto& c : contacts) {
    if (c.a == body)
      out.push_back(c.b);
    else if (c.b == body)
      out.push_back(c.a);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

void register_backend(const std::string& name, BackendFactory factory) {
  if (name.empty() || !factory) throw InputError("register_backend: empty name or factory");
  registry().add(name, std::move(factory));
}

std::vector<std::string> backend_names() { return registry().names(); }

std::unique_ptr<PhysicsBackend> make_backend(const std::string& name, const BackendSetup& setup) {
  const BackendFactory factory = registry().find(name);
  if (!factory) {
    const std::string known = registry().joined_names();
    throw NotFoundError(
        "unknown physics backend '" + name + "'; known backends: " +
        (known.empty() ? "(none registered: call register_builtin_backends())" : known));
  }
  if (!setup.scene || !setup.catalog)
    throw InputError("physics backend '" + name + "': the setup needs a scene and a catalog");
  validate_scene(*setup.scene, *setup.catalog,
                 setup.scene->name.empty() ? "scene" : setup.scene->name);
  Config config;
  config.physics = setup.physics;
  config.validate();
  if (setup.robot) {
    if (!setup.initial_joints.allFinite() ||
        !setup.robot->within_limits(setup.initial_joints, 1e-9)) {
      std::string q;
      for (int i = 0; i < 7; ++i) q += (i ? "," : "") + std::to_string(setup.initial_joints[i]);
      throw InputError("physics backend '" + name + "': initial joint configuration (" + q +
                       ") is outside the joint limits");
    }
    if (!(setup.initial_gripper_width >= 0.0) ||
        setup.initial_gripper_width > setup.robot->description().hand.max_width + 1e-9)
      throw InputError("physics backend '" + name + "': initial gripper width " +
                       std::to_string(setup.initial_gripper_width) + " outside [0, max_width]");
  }
  return factory(setup);
}

}  // namespace nbvgrasp::sim
