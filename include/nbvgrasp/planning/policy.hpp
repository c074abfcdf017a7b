#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "nbvgrasp/core/rng.hpp"
#include "nbvgrasp/core/voxel_grid.hpp"
#include "nbvgrasp/planning/information_gain.hpp"
#include "nbvgrasp/planning/view_sampler.hpp"

namespace nbvgrasp {
struct Config;
}
namespace nbvgrasp::perception {
class TsdfVolume;
class SemanticGrid;
}  // namespace nbvgrasp::perception

namespace nbvgrasp::planning {

/// What a policy sees when it decides (DESIGN section 4): the map, the candidates and the trial
/// state. Everything is borrowed for the duration of one next_view() call.
struct PolicyContext {
  PolicyContext(const perception::TsdfVolume& tsdf, const perception::SemanticGrid& semantic,
                const std::vector<ViewCandidate>& candidates, Rng& rng)
      : tsdf(tsdf), semantic(semantic), candidates(candidates), rng(rng) {}

  const perception::TsdfVolume& tsdf;
  const perception::SemanticGrid& semantic;
  const std::vector<ViewCandidate>& candidates;
  Rng& rng;
  std::string target_class;  ///< the text prompt; "" = every labelled voxel (B_t of S_t)
  int views_so_far = 0;      ///< viewpoints selected so far, the initial view counting as 1
  std::optional<VoxelBox> given_box;  ///< ground-truth target box (geometric-bbox only)
};

struct PolicyDecision {
  bool stop = false;
  int candidate = -1;           ///< position in PolicyContext::candidates when !stop
  std::vector<ViewGain> gains;  ///< per candidate, for logging (empty for policies without gains)
  std::string reason;           ///< why it stopped or chose, for a person
};

/// Where a policy's trial starts observing.
enum class StartView { kInitial, kTop };

/// A next-best-view policy. Implementations may keep state across calls of one trial; create one
/// per trial (make_policy) and use it from one thread.
class Policy {
 public:
  virtual ~Policy() = default;
  virtual std::string name() const = 0;
  /// The next view, or stop.
  virtual PolicyDecision next_view(const PolicyContext& context) = 0;
  /// Single-view baselines (initial, top): observe once and grasp, no stability window.
  virtual bool single_view() const { return false; }
  /// The view observed first: the initial view, or the top view (the robot moves there first).
  virtual StartView start_view() const { return StartView::kInitial; }
  /// Whether the policy needs PolicyContext::given_box (the ground-truth target box).
  virtual bool needs_given_box() const { return false; }
  /// Whether the closed loop asks for a new target view at every policy update (the information
  /// gain policies) or only once the camera has reached the current one (`random`).
  virtual bool replans_every_tick() const { return true; }
};

using PolicyFactory = std::function<std::unique_ptr<Policy>(const Config&)>;

/// Adds (or replaces) a policy under `name`. Thread safe.
void register_policy(const std::string& name, PolicyFactory factory);
/// The built-in policies: initial, top, random, geometric-bbox, semantic. Idempotent.
void register_builtin_policies();
/// A new instance of the named policy configured from `config` (planner.alpha, count_unobserved,
/// ray_stride_px, hemisphere_radius, camera intrinsics, workspace grid). Unknown names throw
/// NotFoundError listing the registered ones.
std::unique_ptr<Policy> make_policy(const std::string& name, const Config& config);
/// Registered names, sorted.
std::vector<std::string> policy_names();

/// The information-gain policies as classes, for direct use and tests.
///
/// `semantic` (the paper, eq. 4-5): G = (1 - alpha) G_g + alpha G_s with B_t the semantic grid's
/// box of the target class; argmax over the candidates, lowest index on ties. `geometric-bbox`
/// (Breyer et al. 2022): rear-side gain counted only inside the given ground-truth box, normalised
/// by its size (alpha = 1 with B = the given box).
class InformationGainPolicy : public Policy {
 public:
  enum class Box { kSemantic, kGiven };
  InformationGainPolicy(std::string name, Box box, double alpha, const GridSpec& grid,
                        const PinholeIntrinsics& K, InformationGainOptions options);
  std::string name() const override { return name_; }
  PolicyDecision next_view(const PolicyContext& context) override;
  bool needs_given_box() const override { return box_ == Box::kGiven; }
  double alpha() const { return alpha_; }

 private:
  std::string name_;
  Box box_;
  double alpha_;
  InformationGain gain_;
};

}  // namespace nbvgrasp::planning
