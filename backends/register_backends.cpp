#include "nbvgrasp/backends/register_backends.hpp"

#include <mutex>

#include "nbvgrasp/backends/ode_backend.hpp"
#ifdef NBVGRASP_HAVE_SIMBODY
#include "nbvgrasp/backends/simbody_backend.hpp"
#endif
#include "nbvgrasp/physics/physics_backend.hpp"

namespace nbvgrasp::backends {

void register_builtin_backends() {
  static std::once_flag once;
  std::call_once(once, [] {
    sim::register_backend("ode", [](const sim::BackendSetup& s) { return make_ode_backend(s); });
#ifdef NBVGRASP_HAVE_SIMBODY
    sim::register_backend("simbody",
                          [](const sim::BackendSetup& s) { return make_simbody_backend(s); });
#endif
  });
}

}  // namespace nbvgrasp::backends
