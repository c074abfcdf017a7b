#pragma once

#include <string>
#include <vector>

#include "nbvgrasp/grasp/grasp_dataset.hpp"
#include "nbvgrasp/grasp/grasp_quality_metrics.hpp"

namespace nbvgrasp::experiment {

/// What `nbvgrasp grasp-model eval` evaluated, for the report's header.
struct GraspModelReportInfo {
  std::string model_path;
  std::vector<std::string> data_dirs;
  std::string engine;  ///< "" = every engine's rows
  std::string kind;    ///< "" = every scene kind's rows
};

/// The evaluation report of the learned grasp quality against the analytic baseline
/// (docs/GRASPING.md, "Learned grasp quality"): metrics.json (every metric and reliability bin
/// per scorer; NaN as null), summary.md (a table scorer x rows, positives, AUC, Brier, best-grasp
/// precision, scenes) and reliability.png (mean predicted vs observed success frequency per bin,
/// one line per scorer, the diagonal for perfect calibration). Creates `dir`; throws InputError
/// when a file cannot be written.
void write_grasp_model_report(const std::vector<grasp::ScorerMetrics>& scorers,
                              const GraspModelReportInfo& info, const std::string& dir);

/// One CSV row per dataset row (`dir`/predictions.csv of `grasp-model eval`): scene, engine,
/// candidate, object, kind, outcome, label, the model's score and the analytic quality, so that
/// choices can be studied offline (e.g. per object the top-scored grasp and whether it clears
/// tau_q). Throws InputError when the file cannot be written or the sizes differ.
void write_grasp_predictions(const grasp::GraspDataset& data, const std::vector<double>& model,
                             const std::string& path);

/// The pieces of write_grasp_model_report.
std::string grasp_model_metrics_json(const std::vector<grasp::ScorerMetrics>& scorers,
                                     const GraspModelReportInfo& info);
std::string grasp_model_summary_markdown(const std::vector<grasp::ScorerMetrics>& scorers,
                                         const GraspModelReportInfo& info);
void plot_reliability(const std::vector<grasp::ScorerMetrics>& scorers, const std::string& path);

}  // namespace nbvgrasp::experiment
