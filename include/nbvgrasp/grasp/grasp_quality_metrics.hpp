#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "nbvgrasp/grasp/grasp_dataset.hpp"

namespace nbvgrasp::grasp {

/// Area under the ROC curve of `scores` against 0/1 `labels` (Mann-Whitney U with average ranks,
/// so tied scores count one half). NaN when the labels hold only one class. Throws InputError when
/// the sizes differ.
double roc_auc(const std::vector<double>& scores, const std::vector<int>& labels);

/// Mean squared difference between score and label; NaN for no rows.
double brier_score(const std::vector<double>& scores, const std::vector<int>& labels);

/// Best-grasp precision: per group (a scene on one engine) the row with the highest score, ties
/// broken by the lowest candidate index and then by row order; precision = fraction of those rows
/// with label 1 (NaN for no groups).
struct BestGraspPrecision {
  double precision = 0.0;
  std::size_t groups = 0;  ///< scenes (groups with at least one row)
  std::size_t hits = 0;    ///< groups whose best row has label 1
};
BestGraspPrecision best_grasp_precision(const std::vector<double>& scores,
                                        const std::vector<int>& labels,
                                        const std::vector<std::string>& groups,
                                        const std::vector<int>& candidates);

/// One bin of a reliability diagram: the rows whose score lies in [lower, upper) (the last bin
/// includes 1; scores are clamped to [0, 1]).
struct ReliabilityBin {
  double lower = 0.0;
  double upper = 0.0;
  std::size_t count = 0;
  double mean_predicted = 0.0;      ///< NaN for an empty bin
  double observed_frequency = 0.0;  ///< fraction of label 1; NaN for an empty bin
};
std::vector<ReliabilityBin> reliability_diagram(const std::vector<double>& scores,
                                                const std::vector<int>& labels, int bins = 10);

/// The metrics of one scorer (the model or the analytic baseline) on a dataset's rows.
struct ScorerMetrics {
  std::string name;  ///< "model", "analytic"
  std::size_t rows = 0;
  std::size_t positives = 0;
  double auc = 0.0;
  double brier = 0.0;
  BestGraspPrecision best_grasp;
  std::vector<ReliabilityBin> reliability;
};

/// All metrics of `scores` (one per row of `data`) against data.labels; groups for the
/// best-grasp precision are (engine, scene). Throws InputError when scores.size() != data.rows().
ScorerMetrics evaluate_scorer(const std::string& name, const std::vector<double>& scores,
                              const GraspDataset& data);

}  // namespace nbvgrasp::grasp
