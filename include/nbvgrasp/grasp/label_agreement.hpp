#pragma once

#include <array>
#include <cstddef>
#include <map>
#include <string>

#include "nbvgrasp/grasp/grasp_dataset.hpp"

namespace nbvgrasp::grasp {

/// A 2x2 table of paired labels: counts[a][b] = pairs that engine A labelled a and engine B
/// labelled b (1 = success, 0 = failure).
struct LabelConfusion {
  std::array<std::array<std::size_t, 2>, 2> counts{};

  std::size_t pairs() const;
  /// Fraction of pairs with the same label; NaN for no pairs.
  double agreement() const;
  /// Cohen's kappa (p_o - p_e) / (1 - p_e) with p_e from both engines' marginal rates; NaN for no
  /// pairs or when both engines give every pair the same single label (p_e = 1).
  double kappa() const;
  void add(int label_a, int label_b) { ++counts[label_a != 0][label_b != 0]; }
};

/// Engine A's outcome type against engine B's on the same grasps.
struct OutcomeAgreement {
  std::size_t pairs = 0;
  std::size_t same_label = 0;                     ///< engine B gives the same 0/1 label
  std::map<std::string, std::size_t> b_outcomes;  ///< engine B's outcome types, counted
};

/// The paired labels of two engines on identical grasps (docs/ENGINES.md): the rows of engine A
/// and engine B that share (scene, candidate), as `nbvgrasp grasp-data generate --backend` writes
/// them for the same spec.
struct LabelAgreement {
  std::string engine_a, engine_b;
  LabelConfusion overall;
  std::size_t same_outcome = 0;                          ///< pairs whose outcome types are equal
  std::size_t unpaired_a = 0;                            ///< engine A rows without an engine B row
  std::size_t unpaired_b = 0;                            ///< engine B rows without an engine A row
  std::size_t scenes = 0;                                ///< scenes with at least one pair
  std::map<std::string, OutcomeAgreement> by_outcome_a;  ///< keyed by engine A's outcome type
  std::map<std::string, LabelConfusion> by_object;  ///< keyed by the grasp's object ("" unknown)
};

/// Pairs the rows of `engine_a` and `engine_b` in `data` by (scene, candidate). Throws InputError
/// when an engine has two rows of the same (scene, candidate), when the engines are the same and
/// when no row pairs.
LabelAgreement compare_engine_labels(const GraspDataset& data, const std::string& engine_a,
                                     const std::string& engine_b);

/// The agreement as Markdown: the confusion matrix, agreement and kappa, a table per outcome type
/// of engine A and one per object, with kappa for objects of at least `min_object_pairs` pairs.
std::string label_agreement_markdown(const LabelAgreement& agreement,
                                     std::size_t min_object_pairs = 20);

/// The same numbers as JSON (NaN as null).
std::string label_agreement_json(const LabelAgreement& agreement);

}  // namespace nbvgrasp::grasp
