#pragma once

#include <memory>

#include "nbvgrasp/physics/physics_backend.hpp"

namespace nbvgrasp::backends {

/// Builds the ODE implementation of sim::PhysicsBackend (docs/PHYSICS.md lists its parameters).
/// Prefer sim::make_backend("ode", setup), which validates the setup first.
std::unique_ptr<sim::PhysicsBackend> make_ode_backend(const sim::BackendSetup& setup);

}  // namespace nbvgrasp::backends
