#include "nbvgrasp/grasp/grasp_quality_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::grasp {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void check_sizes(std::size_t scores, std::size_t labels, const char* what) {
  if (scores != labels)
    throw InputError(std::string(what) + ": " + std::to_string(scores) + " scores for " +
                     std::to_string(labels) + " labels, expected one score per label");
}

}  // namespace

double roc_auc(const std::vector<double>& scores, const std::vector<int>& labels) {
  check_sizes(scores.size(), labels.size(), "roc_auc");
  const std::size_t n = scores.size();
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return scores[a] < scores[b]; });
  // Sum of the positives' ranks (1-based), tied scores sharing their average rank.
  double rank_sum = 0.0;
  std::size_t positives = 0;
  for (std::size_t i = 0; i < n;) {
    std::size_t j = i;
    while (j < n && scores[order[j]] == scores[order[i]]) ++j;
    const double average_rank = 0.5 * static_cast<double>(i + 1 + j);  // mean of i+1 .. j
    for (std::size_t k = i; k < j; ++k)
      if (labels[order[k]] == 1) {
        rank_sum += average_rank;
        ++positives;
      }
    i = j;
  }
  const std::size_t negatives = n - positives;
  if (positives == 0 || negatives == 0) return kNaN;
  const double p = static_cast<double>(positives), q = static_cast<double>(negatives);
  return (rank_sum - p * (p + 1.0) / 2.0) / (p * q);
}

double brier_score(const std::vector<double>& scores, const std::vector<int>& labels) {
  check_sizes(scores.size(), labels.size(), "brier_score");
  if (scores.empty()) return kNaN;
  double sum = 0.0;
  for (std::size_t i = 0; i < scores.size(); ++i) {
    const double d = scores[i] - static_cast<double>(labels[i]);
    sum += d * d;
  }
  return sum / static_cast<double>(scores.size());
}

BestGraspPrecision best_grasp_precision(const std::vector<double>& scores,
                                        const std::vector<int>& labels,
                                        const std::vector<std::string>& groups,
                                        const std::vector<int>& candidates) {
  check_sizes(scores.size(), labels.size(), "best_grasp_precision");
  check_sizes(scores.size(), groups.size(), "best_grasp_precision (groups)");
  check_sizes(scores.size(), candidates.size(), "best_grasp_precision (candidates)");
  std::map<std::string, std::size_t> best;  // group -> row
  for (std::size_t i = 0; i < scores.size(); ++i) {
    auto [it, inserted] = best.emplace(groups[i], i);
    if (inserted) continue;
    const std::size_t b = it->second;
    if (scores[i] > scores[b] || (scores[i] == scores[b] && candidates[i] < candidates[b]))
      it->second = i;
  }
  BestGraspPrecision out;
  out.groups = best.size();
  for (const auto& [group, row] : best)
    if (labels[row] == 1) ++out.hits;
  out.precision =
      out.groups ? static_cast<double>(out.hits) / static_cast<double>(out.groups) : kNaN;
  return out;
}

std::vector<ReliabilityBin> reliability_diagram(const std::vector<double>& scores,
                                                const std::vector<int>& labels, int bins) {
  check_sizes(scores.size(), labels.size(), "reliability_diagram");
  if (bins < 1) throw InputError("reliability_diagram: bins must be at least 1");
  std::vector<ReliabilityBin> out(static_cast<std::size_t>(bins));
  std::vector<double> sum_pred(out.size(), 0.0), sum_pos(out.size(), 0.0);
  for (std::size_t b = 0; b < out.size(); ++b) {
    out[b].lower = static_cast<double>(b) / bins;
    out[b].upper = static_cast<double>(b + 1) / bins;
  }
  for (std::size_t i = 0; i < scores.size(); ++i) {
    if (!std::isfinite(scores[i])) continue;
    const double s = std::clamp(scores[i], 0.0, 1.0);
    const std::size_t b = std::min(out.size() - 1, static_cast<std::size_t>(s * bins));
    ++out[b].count;
    sum_pred[b] += s;
    sum_pos[b] += labels[i] == 1 ? 1.0 : 0.0;
  }
  for (std::size_t b = 0; b < out.size(); ++b) {
    const double c = static_cast<double>(out[b].count);
    out[b].mean_predicted = out[b].count ? sum_pred[b] / c : kNaN;
    out[b].observed_frequency = out[b].count ? sum_pos[b] / c : kNaN;
  }
  return out;
}

ScorerMetrics evaluate_scorer(const std::string& name, const std::vector<double>& scores,
                              const GraspDataset& data) {
  if (scores.size() != data.rows())
    throw InputError("evaluate " + name + ": " + std::to_string(scores.size()) + " scores for " +
                     std::to_string(data.rows()) + " rows");
  ScorerMetrics m;
  m.name = name;
  m.rows = data.rows();
  m.positives = data.positives();
  m.auc = roc_auc(scores, data.labels);
  m.brier = brier_score(scores, data.labels);
  std::vector<std::string> groups(data.rows());
  for (std::size_t i = 0; i < data.rows(); ++i) groups[i] = data.engines[i] + "/" + data.groups[i];
  m.best_grasp = best_grasp_precision(scores, data.labels, groups, data.candidates);
  m.reliability = reliability_diagram(scores, data.labels, 10);
  return m;
}

}  // namespace nbvgrasp::grasp
