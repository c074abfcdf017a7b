#pragma once

namespace nbvgrasp::backends {

/// Registers every physics engine built into this binary with sim::register_backend ("ode", and
/// "simbody" unless configured with -DNBVGRASP_WITH_SIMBODY=OFF). Explicit, not a static
/// initialiser, so that static libraries link correctly; idempotent and thread-safe.
void register_builtin_backends();

}  // namespace nbvgrasp::backends
