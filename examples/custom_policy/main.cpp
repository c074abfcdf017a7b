// A user-defined view policy, registered by name next to the built-in ones and run in one
// closed-loop trial through the installed nbvgrasp package.
//
//   custom_policy [DATA_DIR]   (default: $NBVGRASP_DATA_DIR, else the data/ nbvgrasp was built
//   from)
#include <cstdlib>
#include <exception>
#include <iostream>
#include <memory>
#include <string>

#include "nbvgrasp/backends/register_backends.hpp"
#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/object_catalog.hpp"
#include "nbvgrasp/loop/trial.hpp"
#include "nbvgrasp/planning/policy.hpp"
#include "nbvgrasp/robot/panda_model.hpp"
#include "nbvgrasp/robot/robot_description.hpp"
#include "nbvgrasp/sim/scene.hpp"

namespace {

using namespace nbvgrasp;

// Visits the candidates in the order they were sampled, one per policy update, and stops after
// `budget` views: the simplest policy that moves the camera.
class InOrderPolicy : public planning::Policy {
 public:
  explicit InOrderPolicy(int budget) : budget_(budget) {}
  std::string name() const override { return "in-order"; }
  planning::PolicyDecision next_view(const planning::PolicyContext& context) override {
    planning::PolicyDecision d;
    if (context.views_so_far >= budget_ || context.candidates.empty()) {
      d.stop = true;
      d.reason = "view budget of the example policy reached";
      return d;
    }
    d.candidate = next_++ % static_cast<int>(context.candidates.size());
    d.reason = "next candidate in sampling order";
    return d;
  }
  // A new target only once the camera has reached the current one.
  bool replans_every_tick() const override { return false; }

 private:
  int budget_;
  int next_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string data = argc > 1 ? argv[1] : default_data_dir();
    planning::register_builtin_policies();
    planning::register_policy("in-order", [](const Config& c) {
      return std::make_unique<InOrderPolicy>(c.planner.max_views);
    });
    backends::register_builtin_backends();

    Config config = load_config(data + "/configs/paper.yaml");
    config.planner.policy = "in-order";
    config.planner.max_views = 3;
    config.physics.backend = "ode";
    config.validate();
    const ObjectCatalog catalog = ObjectCatalog::load(data + "/objects/catalog.json");
    const sim::Scene scene = sim::load_scene(data + "/scenes/simple_three.json", catalog);
    const robot::PandaModel robot(robot::load_robot_description(data + "/robots/panda.yaml"));

    loop::TrialOptions options;
    options.seed = 1;
    const loop::TrialResult r = loop::run_trial(scene, catalog, robot, config, options);
    std::cout << "policy " << r.policy << " on " << r.scene << ": " << loop::to_string(r.outcome)
              << " (" << r.outcome_type << ") after " << r.views << " view(s), " << r.search_time()
              << " s\n";
    return r.views >= 1 ? EXIT_SUCCESS : EXIT_FAILURE;
  } catch (const std::exception& e) {
    std::cerr << "custom_policy: " << e.what() << "\n";
    return EXIT_FAILURE;
  }
}
