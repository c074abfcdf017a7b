#include "nbvgrasp/planning/policy.hpp"

#include <algorithm>
#include <sstream>

#include "nbvgrasp/core/config.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/core/registry.hpp"
#include "nbvgrasp/perception/semantic_grid.hpp"
#include "nbvgrasp/perception/tsdf_volume.hpp"

namespace nbvgrasp::planning {
namespace {

Registry<PolicyFactory>& registry() {
  static Registry<PolicyFactory> r;
  return r;
}

/// `initial` and `top`: one viewpoint, then the trial grasps (or aborts).
class SingleViewPolicy : public Policy {
 public:
  SingleViewPolicy(std::string name, StartView start) : name_(std::move(name)), start_(start) {}
  std::string name() const override { return name_; }
  bool single_view() const override { return true; }
  StartView start_view() const override { return start_; }
  PolicyDecision next_view(const PolicyContext&) override {
    PolicyDecision d;
    d.stop = true;
    d.reason = name_ + " observes a single view";
    return d;
  }

 private:
  std::string name_;
  StartView start_;
};

/// `random`: uniform over the candidates, from the trial's generator.
class RandomPolicy : public Policy {
 public:
  std::string name() const override { return "random"; }
  bool replans_every_tick() const override { return false; }
  PolicyDecision next_view(const PolicyContext& ctx) override {
    PolicyDecision d;
    if (ctx.candidates.empty()) {
      d.stop = true;
      d.reason = "no reachable candidate view";
      return d;
    }
    d.candidate = static_cast<int>(uniform_index(ctx.rng, ctx.candidates.size()));
    d.reason = "uniform choice";
    return d;
  }
};

VoxelBox clip_to_grid(const VoxelBox& box, const GridSpec& grid) {
  if (box.empty()) return box;
  VoxelBox out;
  out.lo = box.lo.cwiseMax(VoxelIndex::Zero());
  out.hi = box.hi.cwiseMin(VoxelIndex::Constant(grid.resolution() - 1));
  return out;  // empty when the box lies outside the grid
}

}  // namespace

InformationGainPolicy::InformationGainPolicy(std::string name, Box box, double alpha,
                                             const GridSpec& grid, const PinholeIntrinsics& K,
                                             InformationGainOptions options)
    : name_(std::move(name)), box_(box), alpha_(alpha), gain_(grid, K, options) {
  if (!(alpha >= 0.0 && alpha <= 1.0))
    throw ConfigError("policy " + name_ + ": alpha = " + std::to_string(alpha) +
                      ", expected a value in [0, 1]");
}

PolicyDecision InformationGainPolicy::next_view(const PolicyContext& ctx) {
  PolicyDecision d;
  if (ctx.candidates.empty()) {
    d.stop = true;
    d.reason = "no reachable candidate view";
    return d;
  }
  VoxelBox box;
  if (box_ == Box::kGiven) {
    if (!ctx.given_box)
      throw InputError("policy " + name_ +
                       " needs the ground-truth target box (PolicyContext::given_box)");
    box = clip_to_grid(*ctx.given_box, ctx.tsdf.grid());
  } else {
    box = ctx.target_class.empty() ? ctx.semantic.bounding_box()
                                   : ctx.semantic.bounding_box(ctx.target_class);
  }
  std::vector<Pose> views;
  views.reserve(ctx.candidates.size());
  for (const ViewCandidate& c : ctx.candidates) views.push_back(c.T_world_camera);
  GainResult r = gain_.evaluate_views(ctx.tsdf, views, box, alpha_);
  d.candidate = r.best;
  d.gains = std::move(r.gains);
  std::ostringstream os;
  os << "argmax G = " << d.gains[d.candidate].combined << " (alpha " << alpha_ << ", box "
     << (box.empty() ? std::string("empty") : std::to_string(box.count()) + " voxels") << ")";
  d.reason = os.str();
  return d;
}

void register_policy(const std::string& name, PolicyFactory factory) {
  if (name.empty() || !factory) throw InputError("register_policy: empty name or factory");
  registry().add(name, std::move(factory));
}

void register_builtin_policies() {
  register_policy("initial", [](const Config&) {
    return std::make_unique<SingleViewPolicy>("initial", StartView::kInitial);
  });
  register_policy("top", [](const Config&) {
    return std::make_unique<SingleViewPolicy>("top", StartView::kTop);
  });
  register_policy("random", [](const Config&) { return std::make_unique<RandomPolicy>(); });
  register_policy("geometric-bbox", [](const Config& c) {
    return std::make_unique<InformationGainPolicy>(
        "geometric-bbox", InformationGainPolicy::Box::kGiven, 1.0, c.grid(), c.camera.intrinsics,
        InformationGainOptions::from_config(c));
  });
  register_policy("semantic", [](const Config& c) {
    return std::make_unique<InformationGainPolicy>(
        "semantic", InformationGainPolicy::Box::kSemantic, c.planner.alpha, c.grid(),
        c.camera.intrinsics, InformationGainOptions::from_config(c));
  });
}

std::vector<std::string> policy_names() { return registry().names(); }

std::unique_ptr<Policy> make_policy(const std::string& name, const Config& config) {
  const PolicyFactory factory = registry().find(name);
  if (!factory) {
    const std::string known = registry().joined_names();
    throw NotFoundError("unknown policy '" + name + "' (registered: " +
                        (known.empty() ? "none; call register_builtin_policies()" : known) + ")");
  }
  return factory(config);
}

}  // namespace nbvgrasp::planning
