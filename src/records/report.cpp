#include "nbvgrasp/records/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <tuple>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/records/results_file.hpp"

namespace nbvgrasp::records {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

// One parsed record with what the report needs.
struct Rec {
  std::string experiment, key, sort_id, where, backend, policy, outcome, outcome_type, message;
  std::string target_class;  // "" when the record has none
  std::vector<std::pair<std::string, std::string>> sweep;
  double views = 0.0;
  bool has_timing = false;
  double search_time = 0.0, compute_time = 0.0, robot_time = 0.0;
  std::vector<double> coverage;
};

const std::vector<std::string>& paper_policy_order() {
  static const std::vector<std::string> order = {"initial", "top", "random", "geometric-bbox",
                                                 "semantic"};
  return order;
}

int policy_rank(const std::string& p) {
  const auto& o = paper_policy_order();
  const auto it = std::find(o.begin(), o.end(), p);
  return it == o.end() ? static_cast<int>(o.size()) : static_cast<int>(it - o.begin());
}

// Numbers compare numerically, everything else as text.
bool value_less(const std::string& a, const std::string& b) {
  char* ea = nullptr;
  char* eb = nullptr;
  const double x = std::strtod(a.c_str(), &ea);
  const double y = std::strtod(b.c_str(), &eb);
  const bool na = !a.empty() && ea && *ea == '\0';
  const bool nb = !b.empty() && eb && *eb == '\0';
  if (na && nb && x != y) return x < y;
  if (na != nb) return na;
  return a < b;
}

std::string fixed(double x, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, x);
  return buf;
}

std::string pm(const MeanStd& m, int digits) {
  if (m.n == 0) return "-";
  return fixed(m.mean, digits) + " ± " + fixed(m.std, digits);
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

double number(const json& j, const char* field, const std::string& where) {
  const auto it = j.find(field);
  if (it == j.end() || !it->is_number())
    throw InputError(where + ": " + field + ": missing or not a number");
  return it->get<double>();
}

std::string text(const json& j, const char* field, const std::string& where) {
  const auto it = j.find(field);
  if (it == j.end() || !it->is_string())
    throw InputError(where + ": " + field + ": missing or not a string");
  return it->get<std::string>();
}

// An optional string field: absent gives `fallback`, any other type is an error (json::value()
// would throw a json::type_error that names neither the file nor the field).
std::string optional_text(const json& j, const char* field, const std::string& fallback,
                          const std::string& where) {
  const auto it = j.find(field);
  if (it == j.end()) return fallback;
  if (!it->is_string())
    throw InputError(where + ": " + field + ": expected a string, got " + it->type_name());
  return it->get<std::string>();
}

std::vector<double> per_view_coverage(const json& j) {
  std::vector<double> out;
  const auto it = j.find("view_records");
  if (it == j.end() || !it->is_array()) return out;
  for (const auto& v : *it) {
    const json* c = nullptr;
    if (v.contains("metrics") && v["metrics"].is_object() &&
        v["metrics"].contains("target_coverage"))
      c = &v["metrics"]["target_coverage"];
    else if (v.contains("target_coverage"))
      c = &v["target_coverage"];
    if (!c || !c->is_number()) return {};  // partial coverage is not a curve
    out.push_back(c->get<double>());
  }
  return out;
}

Rec parse_record(const json& j, const std::string& where) {
  if (!j.is_object()) throw InputError(where + ": expected a JSON object");
  Rec r;
  r.where = where;
  r.experiment = optional_text(j, "experiment", "", where);
  r.key = optional_text(j, "key", "", where);
  r.backend = optional_text(j, "backend", "", where);
  r.policy = text(j, "policy", where);
  r.outcome = text(j, "outcome", where);
  static const std::set<std::string> outcomes = {"success", "abort", "grasp-failure",
                                                 "physics-error", "error"};
  if (!outcomes.count(r.outcome))
    throw InputError(where + ": outcome: '" + r.outcome +
                     "' is not one of success, abort, grasp-failure, physics-error, error");
  r.outcome_type = optional_text(j, "outcome_type", r.outcome, where);
  r.message = optional_text(j, "message", "", where);
  if (j.contains("target") && j["target"].is_object())
    r.target_class = optional_text(j["target"], "class", "", where + ": target");
  if (j.contains("sweep") && j["sweep"].is_object())
    for (auto it = j["sweep"].begin(); it != j["sweep"].end(); ++it)
      r.sweep.emplace_back(it.key(), it->is_string() ? it->get<std::string>() : it->dump());
  if (r.outcome != "error") {
    r.views = number(j, "views", where);
    const auto t = j.find("timing");
    if (t == j.end() || !t->is_object())
      throw InputError(where + ": timing: missing or not an object");
    r.search_time = number(*t, "search_time", where + ": timing");
    r.compute_time =
        t->contains("compute_time") ? number(*t, "compute_time", where + ": timing") : 0.0;
    r.robot_time =
        j.contains("robot_time") ? number(j, "robot_time", where) : r.search_time - r.compute_time;
    r.has_timing = true;
    r.coverage = per_view_coverage(j);
  }
  if (!r.key.empty()) {
    r.sort_id = r.key;
  } else {
    r.sort_id = "scene=" + optional_text(j, "scene", "", where) +
                "|seed=" + (j.contains("seed") ? j["seed"].dump() : "") + "|policy=" + r.policy +
                "|backend=" + r.backend;
  }
  return r;
}

}  // namespace

MeanStd mean_std(const std::vector<double>& values) {
  MeanStd m;
  m.n = values.size();
  if (values.empty()) return m;
  double sum = 0.0;
  for (double v : values) sum += v;
  m.mean = sum / static_cast<double>(values.size());
  if (values.size() > 1) {
    double ss = 0.0;
    for (double v : values) ss += (v - m.mean) * (v - m.mean);
    m.std = std::sqrt(ss / static_cast<double>(values.size() - 1));
  }
  return m;
}

std::string ReportGroup::label() const {
  std::string s = policy;
  for (const auto& [k, v] : sweep) s += ", " + k + "=" + v;
  return s;
}

Report build_report(const std::vector<std::string>& jsonl_files) {
  if (jsonl_files.empty()) throw InputError("report: no result files given");
  Report report;
  std::vector<std::pair<Rec, std::string>>
      recs;  // record, its line (tie-break for keyless records)
  std::map<std::pair<std::string, std::string>, std::string> seen;  // (experiment, key) -> where
  for (const std::string& file : jsonl_files) {
    if (!fs::is_regular_file(file)) throw InputError(file + ": no such result file");
    std::ifstream probe(file);
    if (!probe) throw InputError(file + ": cannot read");
    report.inputs.push_back(file);
    const ResultsFile rf = read_results_file(file);
    if (rf.torn_tail)
      report.warnings.push_back(
          file + ": skipped an incomplete last line (" + std::to_string(rf.torn_text.size()) +
          " bytes; the run is still writing or was interrupted: rerun it to complete)");
    // Line numbers for messages: read_results_file skips blank lines, so count them here.
    std::ifstream in(file);
    std::string line;
    std::size_t line_no = 0, index = 0;
    while (index < rf.lines.size() && std::getline(in, line)) {
      ++line_no;
      if (line != rf.lines[index]) continue;
      const std::string where = file + ":" + std::to_string(line_no);
      // Records nest a few levels; the bound keeps dump() of sweep values off the stack limit.
      constexpr int kMaxDepth = 64;
      json parsed;
      try {
        parsed = json::parse(line, [&](int depth, json::parse_event_t, json&) {
          if (depth > kMaxDepth)
            throw InputError(where + ": JSON nested deeper than " + std::to_string(kMaxDepth) +
                             " levels");
          return true;
        });
      } catch (const json::exception& e) {
        throw InputError(where + ": not a valid JSON record: " + e.what());
      }
      Rec r = parse_record(parsed, where);
      if (!r.key.empty()) {
        const auto [it, inserted] = seen.emplace(std::make_pair(r.experiment, r.key), where);
        if (!inserted)
          throw InputError(where + ": key '" + r.key + "' is also recorded at " + it->second +
                           " (merged the same results twice?)");
      }
      recs.emplace_back(std::move(r), line);
      ++index;
    }
  }
  report.records = recs.size();
  std::sort(recs.begin(), recs.end(), [](const auto& a, const auto& b) {
    return std::tie(a.first.experiment, a.first.sort_id, a.second) <
           std::tie(b.first.experiment, b.first.sort_id, b.second);
  });
  for (const auto& [r, line] : recs)
    for (const auto& kv : r.sweep)
      if (std::find(report.sweep_keys.begin(), report.sweep_keys.end(), kv.first) ==
          report.sweep_keys.end())
        report.sweep_keys.push_back(kv.first);

  // Group: experiment, backend, policy, sweep values.
  using GroupKey = std::tuple<std::string, std::string, std::string,
                              std::vector<std::pair<std::string, std::string>>>;
  std::map<GroupKey, std::vector<const Rec*>> groups;
  for (const auto& [r, line] : recs)
    groups[GroupKey{r.experiment, r.backend, r.policy, r.sweep}].push_back(&r);

  for (const auto& [gk, members] : groups) {
    ReportGroup g;
    std::tie(g.experiment, g.backend, g.policy, g.sweep) = gk;
    std::vector<double> views, search, robot, compute;
    std::vector<std::vector<double>> curves;
    for (const Rec* r : members) {
      ++g.trials;
      if (r->outcome == "success")
        ++g.success;
      else if (r->outcome == "abort")
        ++g.abort;
      else if (r->outcome == "grasp-failure")
        ++g.grasp_failure, ++g.failure_types[r->outcome_type];
      else if (r->outcome == "physics-error")
        ++g.physics_error;
      else
        ++g.error;
      if (r->outcome == "physics-error" || r->outcome == "error")
        g.problems.emplace_back(r->key.empty() ? r->where : r->key, r->outcome + ": " + r->message);
      if (r->has_timing) {
        views.push_back(r->views);
        search.push_back(r->search_time);
        robot.push_back(r->robot_time);
        compute.push_back(r->compute_time);
      }
      if (!r->coverage.empty()) curves.push_back(r->coverage);
      if (!r->target_class.empty()) {
        auto& t = g.by_target[r->target_class];
        ++t.first;
        if (r->outcome == "success") ++t.second;
      }
    }
    g.views = mean_std(views);
    g.search_time = mean_std(search);
    g.robot_time = mean_std(robot);
    g.compute_time = mean_std(compute);
    g.coverage_trials = curves.size();
    if (!curves.empty()) {
      std::size_t longest = 0;
      for (const auto& c : curves) longest = std::max(longest, c.size());
      g.coverage.assign(longest, 0.0);
      for (std::size_t v = 0; v < longest; ++v) {
        double sum = 0.0;
        for (const auto& c : curves) sum += c[std::min(v, c.size() - 1)];
        g.coverage[v] = sum / static_cast<double>(curves.size());
      }
    }
    report.groups.push_back(std::move(g));
  }
  std::stable_sort(report.groups.begin(), report.groups.end(),
                   [](const ReportGroup& a, const ReportGroup& b) {
                     if (a.experiment != b.experiment) return a.experiment < b.experiment;
                     if (a.backend != b.backend) return a.backend < b.backend;
                     if (policy_rank(a.policy) != policy_rank(b.policy))
                       return policy_rank(a.policy) < policy_rank(b.policy);
                     if (a.policy != b.policy) return a.policy < b.policy;
                     for (std::size_t i = 0; i < std::min(a.sweep.size(), b.sweep.size()); ++i) {
                       if (a.sweep[i].first != b.sweep[i].first)
                         return a.sweep[i].first < b.sweep[i].first;
                       if (a.sweep[i].second != b.sweep[i].second)
                         return value_less(a.sweep[i].second, b.sweep[i].second);
                     }
                     return a.sweep.size() < b.sweep.size();
                   });
  return report;
}

std::string report_markdown(const Report& report) {
  std::ostringstream md;
  md << "# nbvgrasp results\n\n";
  md << report.records << " trial records from " << report.inputs.size() << " file(s).\n";
  for (const auto& w : report.warnings) md << "\n> warning: " << w << "\n";
  std::size_t i = 0;
  while (i < report.groups.size()) {
    std::size_t j = i;
    while (j < report.groups.size() && report.groups[j].experiment == report.groups[i].experiment &&
           report.groups[j].backend == report.groups[i].backend)
      ++j;
    std::vector<std::string> keys;
    std::size_t trials = 0;
    for (std::size_t k = i; k < j; ++k) {
      trials += report.groups[k].trials;
      for (const auto& kv : report.groups[k].sweep)
        if (std::find(keys.begin(), keys.end(), kv.first) == keys.end()) keys.push_back(kv.first);
    }
    const ReportGroup& first = report.groups[i];
    md << "\n## "
       << (first.experiment.empty() ? "(records without an experiment)" : first.experiment)
       << " — backend " << (first.backend.empty() ? "?" : first.backend) << ", " << trials
       << " trials\n\n";
    md << "| Method |";
    for (const auto& k : keys) md << " " << k << " |";
    md << " SR (%) ↑ | AR (%) ↓ | GFR (%) ↓ | PE (%) | Views ↓ | Time (s) ↓ | Trials |\n|---|";
    for (std::size_t k = 0; k < keys.size(); ++k) md << "---|";
    md << "---|---|---|---|---|---|---|\n";
    for (std::size_t k = i; k < j; ++k) {
      const ReportGroup& g = report.groups[k];
      md << "| " << g.policy << " |";
      for (const auto& key : keys) {
        std::string v = "";
        for (const auto& kv : g.sweep)
          if (kv.first == key) v = kv.second;
        md << " " << v << " |";
      }
      md << " " << fixed(g.rate(g.success), 1) << " | " << fixed(g.rate(g.abort), 1) << " | "
         << fixed(g.rate(g.grasp_failure), 1) << " | " << fixed(g.rate(g.physics_error), 1) << " | "
         << pm(g.views, 2) << " | " << pm(g.search_time, 2) << " | " << g.trials
         << (g.error ? " (" + std::to_string(g.error) + " errors)" : "") << " |\n";
    }
    // Details: failure types and problem trials.
    bool any_failures = false, any_problems = false;
    for (std::size_t k = i; k < j; ++k) {
      any_failures |= !report.groups[k].failure_types.empty();
      any_problems |= !report.groups[k].problems.empty();
    }
    if (any_failures) {
      md << "\nGrasp failures by type:\n\n";
      for (std::size_t k = i; k < j; ++k) {
        const ReportGroup& g = report.groups[k];
        if (g.failure_types.empty()) continue;
        md << "- " << g.label() << ":";
        bool first_type = true;
        for (const auto& [type, n] : g.failure_types) {
          md << (first_type ? " " : ", ") << type << " " << n;
          first_type = false;
        }
        md << "\n";
      }
    }
    // Success per target class: which objects the whole pipeline grasps, per row.
    std::set<std::string> classes;
    for (std::size_t k = i; k < j; ++k)
      for (const auto& kv : report.groups[k].by_target) classes.insert(kv.first);
    if (!classes.empty()) {
      md << "\nSuccesses / trials by target class:\n\n| Target |";
      for (std::size_t k = i; k < j; ++k) md << " " << report.groups[k].label() << " |";
      md << "\n|---|";
      for (std::size_t k = i; k < j; ++k) md << "---|";
      md << "\n";
      for (const std::string& c : classes) {
        md << "| " << c << " |";
        for (std::size_t k = i; k < j; ++k) {
          const auto& bt = report.groups[k].by_target;
          const auto it = bt.find(c);
          if (it == bt.end())
            md << " - |";
          else
            md << " " << it->second.second << " / " << it->second.first << " |";
        }
        md << "\n";
      }
    }
    if (any_problems) {
      md << "\nPhysics errors (PE) and trial errors:\n\n";
      for (std::size_t k = i; k < j; ++k)
        for (const auto& [id, msg] : report.groups[k].problems)
          md << "- `" << id << "`: " << msg << "\n";
    }
    i = j;
  }
  md << "\nSR, AR, GFR and PE are percentages of all trials of a row: SR = target grasped and "
        "held, AR = no grasp "
        "executed within the view budget, GFR = a grasp was executed and failed (missed, wrong "
        "object, slipped, "
        "unreachable, collision), PE = the physics engine failed (counted separately, not in GFR); "
        "trials that "
        "threw (errors) count in Trials only. Views and Time (search time = simulated exploration "
        "motion + "
        "planner compute, wall clock) are mean ± sample std over all trials except errors.\n";
  return md.str();
}

std::string report_csv(const Report& report) {
  std::ostringstream csv;
  csv << "experiment,backend,policy";
  for (const auto& k : report.sweep_keys) csv << "," << csv_field(k);
  csv << ",trials,success,abort,grasp_failure,physics_error,error,sr_pct,ar_pct,gfr_pct,pe_pct,"
         "views_mean,views_std,search_time_mean,search_time_std,robot_time_mean,robot_time_std,"
         "compute_time_mean,compute_time_std\n";
  auto num = [](double x) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6g", x);
    return std::string(buf);
  };
  for (const ReportGroup& g : report.groups) {
    csv << csv_field(g.experiment) << "," << csv_field(g.backend) << "," << csv_field(g.policy);
    for (const auto& key : report.sweep_keys) {
      std::string v;
      for (const auto& kv : g.sweep)
        if (kv.first == key) v = kv.second;
      csv << "," << csv_field(v);
    }
    csv << "," << g.trials << "," << g.success << "," << g.abort << "," << g.grasp_failure << ","
        << g.physics_error << "," << g.error << "," << num(g.rate(g.success)) << ","
        << num(g.rate(g.abort)) << "," << num(g.rate(g.grasp_failure)) << ","
        << num(g.rate(g.physics_error)) << "," << num(g.views.mean) << "," << num(g.views.std)
        << "," << num(g.search_time.mean) << "," << num(g.search_time.std) << ","
        << num(g.robot_time.mean) << "," << num(g.robot_time.std) << "," << num(g.compute_time.mean)
        << "," << num(g.compute_time.std) << "\n";
  }
  return csv.str();
}

std::string report_json(const Report& report) {
  nlohmann::ordered_json arr = nlohmann::ordered_json::array();
  auto ms = [](const MeanStd& m) {
    return nlohmann::ordered_json{{"mean", m.mean}, {"std", m.std}, {"n", m.n}};
  };
  for (const ReportGroup& g : report.groups) {
    nlohmann::ordered_json j;
    j["experiment"] = g.experiment;
    j["backend"] = g.backend;
    j["policy"] = g.policy;
    nlohmann::ordered_json sweep = nlohmann::ordered_json::object();
    for (const auto& [k, v] : g.sweep) sweep[k] = v;
    j["sweep"] = sweep;
    j["trials"] = g.trials;
    j["success"] = g.success;
    j["abort"] = g.abort;
    j["grasp_failure"] = g.grasp_failure;
    j["physics_error"] = g.physics_error;
    j["error"] = g.error;
    j["sr_pct"] = g.rate(g.success);
    j["ar_pct"] = g.rate(g.abort);
    j["gfr_pct"] = g.rate(g.grasp_failure);
    j["pe_pct"] = g.rate(g.physics_error);
    j["failure_types"] = g.failure_types;
    j["views"] = ms(g.views);
    j["search_time"] = ms(g.search_time);
    j["robot_time"] = ms(g.robot_time);
    j["compute_time"] = ms(g.compute_time);
    j["coverage"] = g.coverage;
    arr.push_back(j);
  }
  return arr.dump();
}

namespace {

// ---- plots (OpenCV drawing; colours are BGR) ----

const cv::Scalar kWhite(255, 255, 255), kBlack(0, 0, 0), kGrid(220, 220, 220), kText(40, 40, 40);
const cv::Scalar kSuccess(80, 175, 76), kFailure(0, 152, 255), kPhysics(54, 67, 244),
    kError(156, 39, 176), kAbort(158, 158, 158), kBar(180, 119, 31);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

void put(cv::Mat& img, const std::string& s, cv::Point p, double scale = 0.45,
         const cv::Scalar& c = kText, int thickness = 1) {
  cv::putText(img, s, p, kFont, scale, c, thickness, cv::LINE_AA);
}

int text_width(const std::string& s, double scale = 0.45) {
  int baseline = 0;
  return cv::getTextSize(s, kFont, scale, 1, &baseline).width;
}

// Plot size limits: the plots stay readable (and their images bounded in size) however many groups
// or however long the names in the records; the Markdown and CSV tables always list everything.
constexpr std::size_t kMaxPlotRows = 60;
constexpr std::size_t kMaxLabelChars = 60;

std::size_t plot_rows(const Report& report) { return std::min(report.groups.size(), kMaxPlotRows); }

std::string rows_note(const Report& report) {
  if (report.groups.size() <= kMaxPlotRows) return "";
  return " [first " + std::to_string(kMaxPlotRows) + " of " + std::to_string(report.groups.size()) +
         " groups; all in the tables]";
}

std::string plot_label(const Report& report, const ReportGroup& g) {
  std::set<std::string> experiments;
  for (const auto& x : report.groups) experiments.insert(x.experiment);
  std::string s = g.policy;
  for (const auto& [k, v] : g.sweep) {
    const auto dot = k.rfind('.');
    s += " " + (dot == std::string::npos ? k : k.substr(dot + 1)) + "=" + v;
  }
  if (experiments.size() > 1) s = g.experiment + ": " + s;
  if (s.size() > kMaxLabelChars) s = s.substr(0, kMaxLabelChars - 3) + "...";
  return s;
}

struct Frame {
  cv::Mat img;
  int left, top, width, height;  // plot area
};

// One row per plotted group (plot_rows); the title says when groups were left out.
Frame horizontal_frame(const Report& report, const std::string& title) {
  const std::size_t rows = plot_rows(report);
  int label_w = 0;
  for (std::size_t i = 0; i < rows; ++i)
    label_w = std::max(label_w, text_width(plot_label(report, report.groups[i])));
  Frame f;
  f.left = label_w + 20;
  f.top = 50;
  f.width = 560;
  f.height = static_cast<int>(std::max<std::size_t>(rows, 1)) * 34;
  f.img = cv::Mat(f.top + f.height + 70, f.left + f.width + 110, CV_8UC3, kWhite);
  put(f.img, title + rows_note(report), {10, 28}, 0.6, kBlack, 1);
  return f;
}

void x_axis(Frame& f, double max_value, int ticks, const std::string& unit) {
  for (int t = 0; t <= ticks; ++t) {
    const int x = f.left + static_cast<int>(std::lround(f.width * t / static_cast<double>(ticks)));
    cv::line(f.img, {x, f.top}, {x, f.top + f.height}, kGrid, 1);
    const double v = max_value * t / ticks;
    const std::string s = v == std::floor(v) ? fixed(v, 0) : fixed(v, 1);
    put(f.img, s, {x - text_width(s) / 2, f.top + f.height + 18});
  }
  cv::line(f.img, {f.left, f.top + f.height}, {f.left + f.width, f.top + f.height}, kBlack, 1);
  cv::line(f.img, {f.left, f.top}, {f.left, f.top + f.height}, kBlack, 1);
  put(f.img, unit, {f.left + f.width / 2 - text_width(unit) / 2, f.top + f.height + 40});
}

void write_png(const std::string& path, const cv::Mat& img) {
  if (!cv::imwrite(path, img)) throw InputError(path + ": cannot write the plot");
}

void plot_outcomes(const Report& report, const std::string& path) {
  Frame f = horizontal_frame(
      report, "Trial outcomes per policy (SR green, GFR orange, PE red, error purple, AR grey)");
  x_axis(f, 100.0, 10, "% of trials");
  for (std::size_t i = 0; i < plot_rows(report); ++i) {
    const ReportGroup& g = report.groups[i];
    const int y0 = f.top + static_cast<int>(i) * 34 + 6;
    const int y1 = y0 + 22;
    const std::string label = plot_label(report, g);
    put(f.img, label, {f.left - 10 - text_width(label), y0 + 16});
    double acc = 0.0;
    const std::pair<std::size_t, cv::Scalar> parts[] = {{g.success, kSuccess},
                                                        {g.grasp_failure, kFailure},
                                                        {g.physics_error, kPhysics},
                                                        {g.error, kError},
                                                        {g.abort, kAbort}};
    for (const auto& [count, colour] : parts) {
      const double w = g.rate(count);
      const int x0 = f.left + static_cast<int>(std::lround(f.width * acc / 100.0));
      const int x1 = f.left + static_cast<int>(std::lround(f.width * (acc + w) / 100.0));
      if (x1 > x0) cv::rectangle(f.img, {x0, y0}, {x1, y1}, colour, cv::FILLED);
      acc += w;
    }
    put(f.img, "SR " + fixed(g.rate(g.success), 0) + "%", {f.left + f.width + 8, y0 + 16});
  }
  write_png(path, f.img);
}

void plot_views(const Report& report, const std::string& path) {
  double max_v = 1.0;
  for (const auto& g : report.groups) max_v = std::max(max_v, g.views.mean + g.views.std);
  const double axis_max = std::ceil(max_v);
  const int ticks = static_cast<int>(std::min(axis_max, 15.0));
  Frame f = horizontal_frame(report, "Views per trial (mean, whiskers: +- 1 std)");
  x_axis(f, axis_max, std::max(ticks, 1), "viewpoints");
  auto to_x = [&](double v) {
    return f.left + static_cast<int>(std::lround(f.width * v / axis_max));
  };
  for (std::size_t i = 0; i < plot_rows(report); ++i) {
    const ReportGroup& g = report.groups[i];
    const int y0 = f.top + static_cast<int>(i) * 34 + 6;
    const int y1 = y0 + 22;
    const std::string label = plot_label(report, g);
    put(f.img, label, {f.left - 10 - text_width(label), y0 + 16});
    if (g.views.n == 0) continue;
    cv::rectangle(f.img, {f.left, y0}, {to_x(g.views.mean), y1}, kBar, cv::FILLED);
    const int ym = (y0 + y1) / 2;
    const int lo = to_x(std::max(0.0, g.views.mean - g.views.std)),
              hi = to_x(g.views.mean + g.views.std);
    cv::line(f.img, {lo, ym}, {hi, ym}, kBlack, 1);
    cv::line(f.img, {lo, y0 + 5}, {lo, y1 - 5}, kBlack, 1);
    cv::line(f.img, {hi, y0 + 5}, {hi, y1 - 5}, kBlack, 1);
    put(f.img, fixed(g.views.mean, 2), {f.left + f.width + 8, y0 + 16});
  }
  write_png(path, f.img);
}

void plot_coverage(const Report& report, const std::string& path) {
  std::size_t max_views = 1;
  for (const auto& g : report.groups) max_views = std::max(max_views, g.coverage.size());
  const int left = 70, top = 50, width = 600, height = 360;
  int legend_w = 0;
  for (const auto& g : report.groups)
    if (!g.coverage.empty()) legend_w = std::max(legend_w, text_width(plot_label(report, g)));
  cv::Mat img(top + height + 70, left + width + legend_w + 70, CV_8UC3, kWhite);
  put(img, "Target surface coverage vs. views (mean; finished trials carried forward)", {10, 28},
      0.6, kBlack);
  auto to_x = [&](double v) {
    return left +
           static_cast<int>(std::lround(width * (max_views > 1 ? (v - 1) / (max_views - 1) : 0.5)));
  };
  auto to_y = [&](double c) { return top + height - static_cast<int>(std::lround(height * c)); };
  for (int t = 0; t <= 10; ++t) {
    const int y = to_y(t / 10.0);
    cv::line(img, {left, y}, {left + width, y}, kGrid, 1);
    put(img, fixed(t / 10.0, 1), {left - 35, y + 5});
  }
  const std::size_t tick_step = (max_views + 29) / 30;  // at most 30 labelled ticks
  for (std::size_t v = 1; v <= max_views; v += tick_step) {
    const int x = to_x(static_cast<double>(v));
    cv::line(img, {x, top + height}, {x, top + height + 5}, kBlack, 1);
    put(img, std::to_string(v), {x - text_width(std::to_string(v)) / 2, top + height + 20});
  }
  cv::rectangle(img, {left, top}, {left + width, top + height}, kBlack, 1);
  put(img, "view", {left + width / 2 - 15, top + height + 42});
  const cv::Scalar palette[] = {{180, 119, 31},  {14, 127, 255}, {44, 160, 44},   {40, 39, 214},
                                {189, 103, 148}, {75, 86, 140},  {194, 119, 227}, {127, 127, 127},
                                {34, 189, 188},  {207, 190, 23}};
  int legend_y = top + 10;
  std::size_t series = 0;
  for (const auto& g : report.groups) {
    if (g.coverage.empty()) continue;
    const cv::Scalar c = palette[series++ % 10];
    for (std::size_t v = 0; v < g.coverage.size(); ++v) {
      const cv::Point p(to_x(static_cast<double>(v + 1)), to_y(g.coverage[v]));
      cv::circle(img, p, 3, c, cv::FILLED, cv::LINE_AA);
      if (v > 0)
        cv::line(img, {to_x(static_cast<double>(v)), to_y(g.coverage[v - 1])}, p, c, 2,
                 cv::LINE_AA);
    }
    cv::line(img, {left + width + 15, legend_y - 4}, {left + width + 35, legend_y - 4}, c, 2);
    put(img, plot_label(report, g), {left + width + 40, legend_y});
    legend_y += 20;
  }
  write_png(path, img);
}

void write_text(const std::string& path, const std::string& content) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw InputError(path + ": cannot open for writing");
  out << content;
  if (!out) throw InputError(path + ": write failed");
}

}  // namespace

std::vector<std::string> write_report(const Report& report, const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec || !fs::is_directory(dir))
    throw InputError(dir + ": cannot create the report folder" +
                     (ec ? ": " + ec.message() : std::string()));
  std::vector<std::string> files;
  auto file = [&](const std::string& name) {
    files.push_back((fs::path(dir) / name).string());
    return files.back();
  };
  write_text(file("report.md"), report_markdown(report));
  write_text(file("report.csv"), report_csv(report));
  if (!report.groups.empty()) {
    plot_outcomes(report, file("outcomes.png"));
    plot_views(report, file("views.png"));
    const bool any_coverage = std::any_of(report.groups.begin(), report.groups.end(),
                                          [](const ReportGroup& g) { return !g.coverage.empty(); });
    if (any_coverage) plot_coverage(report, file("coverage.png"));
  }
  return files;
}

}  // namespace nbvgrasp::records
