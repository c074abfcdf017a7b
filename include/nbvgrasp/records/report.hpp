#pragma once

#include <cstddef>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace nbvgrasp::records {

/// Mean and sample standard deviation (n - 1; 0 for fewer than two values).
struct MeanStd {
  double mean = 0.0;
  double std = 0.0;
  std::size_t n = 0;
};

MeanStd mean_std(const std::vector<double>& values);

/// The trials of one table row: one experiment, one policy, one combination of sweep values.
/// Rates are fractions of `trials` (every record, errors included), so that
/// success + abort + grasp_failure + physics_error + error = trials (docs/EXPERIMENTS.md).
struct ReportGroup {
  std::string experiment;  ///< "" for records without one (e.g. `nbvgrasp trial --out`)
  std::string backend;
  std::string policy;
  std::vector<std::pair<std::string, std::string>> sweep;  ///< swept key = value
  std::size_t trials = 0;
  std::size_t success = 0;        ///< SR: the target was grasped and held
  std::size_t abort = 0;          ///< AR: no grasp executed within the view budget
  std::size_t grasp_failure = 0;  ///< GFR: a grasp was executed and failed (missed, slipped, ...)
  std::size_t physics_error =
      0;                  ///< the engine blew up (in the trial or the grasp); listed, not in GFR
  std::size_t error = 0;  ///< the trial threw (outcome "error"); listed, not in any rate above
  std::map<std::string, std::size_t> failure_types;  ///< grasp-failure outcome_type -> count
  MeanStd views;         ///< viewpoints per trial (records with outcome "error" excluded)
  MeanStd search_time;   ///< timing.search_time = robot_time + compute_time (s)
  MeanStd robot_time;    ///< simulated exploration motion (s)
  MeanStd compute_time;  ///< planner compute, wall clock (s)
  /// Keys (or scene/seed) and messages of physics-error and error trials, sorted by key.
  std::vector<std::pair<std::string, std::string>> problems;
  /// Mean target coverage after view v (index v - 1), a trial's last value carried forward after it
  /// ended; empty when no record has per-view coverage.
  std::vector<double> coverage;
  std::size_t coverage_trials = 0;  ///< records with per-view coverage
  /// Target class -> (trials, successes), from the records' `target.class` (records without one
  /// are left out).
  std::map<std::string, std::pair<std::size_t, std::size_t>> by_target;

  double rate(std::size_t count) const {
    return trials ? 100.0 * static_cast<double>(count) / trials : 0.0;
  }
  /// "policy" or "policy, planner.alpha=0.5, ..."
  std::string label() const;
};

struct Report {
  std::vector<ReportGroup> groups;  ///< experiment, then policy (paper order), then sweep values
  std::vector<std::string> sweep_keys;  ///< union over all records, in first-seen order
  std::vector<std::string> inputs;
  std::size_t records = 0;
  std::vector<std::string> warnings;  ///< e.g. an incomplete last line skipped
};

/// Reads JSONL result files (records of `nbvgrasp experiment` or `nbvgrasp trial --out`) and groups
/// them. The result does not depend on the order of the files or of the lines. Throws InputError
/// for an unreadable file, an invalid line that is not the last one, a record without the required
/// fields
/// ("<file>:<line>: <field>: ..."), or a key recorded twice (naming both places). An incomplete
/// last line (a run still writing or interrupted) is skipped with a warning.
Report build_report(const std::vector<std::string>& jsonl_files);

/// The paper's table format (SR %, AR %, GFR %, Views mean ± std, Time mean ± std), one table per
/// experiment, plus failure types, problem trials and the definitions.
std::string report_markdown(const Report& report);

/// One row per group with every count, rate and statistic (machine-readable).
std::string report_csv(const Report& report);

/// The groups as a JSON array (for --json).
std::string report_json(const Report& report);

/// Writes report.md, report.csv, outcomes.png (stacked SR/GFR/PE/AR bars), views.png (mean ± std)
/// and, when any record has per-view coverage, coverage.png into `dir` (created). Returns the files
/// written.
std::vector<std::string> write_report(const Report& report, const std::string& dir);

}  // namespace nbvgrasp::records
