#include "nbvgrasp/grasp/label_agreement.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <utility>

#include <nlohmann/json.hpp>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::grasp {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using Key = std::pair<std::string, int>;  // (scene, candidate)

std::map<Key, std::size_t> rows_of(const GraspDataset& data, const std::string& engine) {
  std::map<Key, std::size_t> out;
  for (std::size_t i = 0; i < data.rows(); ++i) {
    if (data.engines[i] != engine) continue;
    const Key key{data.groups[i], data.candidates[i]};
    if (!out.emplace(key, i).second)
      throw InputError("grasp label agreement: engine '" + engine + "' has two rows of scene '" +
                       key.first + "' candidate " + std::to_string(key.second) +
                       " (a dataset directory given twice, or two runs of the same spec?)");
  }
  return out;
}

std::string fixed(double v, int digits) {
  if (std::isnan(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

nlohmann::json number_or_null(double v) {
  return std::isnan(v) ? nlohmann::json() : nlohmann::json(v);
}

nlohmann::json confusion_json(const LabelConfusion& c) {
  return {{"pairs", c.pairs()},
          {"both_success", c.counts[1][1]},
          {"a_success_b_failure", c.counts[1][0]},
          {"a_failure_b_success", c.counts[0][1]},
          {"both_failure", c.counts[0][0]},
          {"agreement", number_or_null(c.agreement())},
          {"kappa", number_or_null(c.kappa())}};
}

}  // namespace

std::size_t LabelConfusion::pairs() const {
  return counts[0][0] + counts[0][1] + counts[1][0] + counts[1][1];
}

double LabelConfusion::agreement() const {
  const std::size_t n = pairs();
  if (n == 0) return kNaN;
  return static_cast<double>(counts[0][0] + counts[1][1]) / static_cast<double>(n);
}

double LabelConfusion::kappa() const {
  const double n = static_cast<double>(pairs());
  if (n == 0) return kNaN;
  const double a1 = static_cast<double>(counts[1][0] + counts[1][1]) / n;
  const double b1 = static_cast<double>(counts[0][1] + counts[1][1]) / n;
  const double p_e = a1 * b1 + (1.0 - a1) * (1.0 - b1);
  if (!(p_e < 1.0)) return kNaN;
  return (agreement() - p_e) / (1.0 - p_e);
}

LabelAgreement compare_engine_labels(const GraspDataset& data, const std::string& engine_a,
                                     const std::string& engine_b) {
  if (engine_a == engine_b)
    throw InputError("grasp label agreement: both engines are '" + engine_a +
                     "' (expected two different engines, e.g. ode and simbody)");
  const std::map<Key, std::size_t> a = rows_of(data, engine_a);
  const std::map<Key, std::size_t> b = rows_of(data, engine_b);
  LabelAgreement out;
  out.engine_a = engine_a;
  out.engine_b = engine_b;
  std::set<std::string> scenes;
  for (const auto& [key, ia] : a) {
    const auto it = b.find(key);
    if (it == b.end()) {
      ++out.unpaired_a;
      continue;
    }
    const std::size_t ib = it->second;
    const int la = data.labels[ia], lb = data.labels[ib];
    out.overall.add(la, lb);
    if (data.outcomes[ia] == data.outcomes[ib]) ++out.same_outcome;
    OutcomeAgreement& o = out.by_outcome_a[data.outcomes[ia]];
    ++o.pairs;
    if (la == lb) ++o.same_label;
    ++o.b_outcomes[data.outcomes[ib]];
    out.by_object[data.objects[ia]].add(la, lb);
    scenes.insert(key.first);
  }
  out.unpaired_b = b.size() - out.overall.pairs();
  out.scenes = scenes.size();
  if (out.overall.pairs() == 0)
    throw InputError("grasp label agreement: no (scene, candidate) has rows of both '" + engine_a +
                     "' (" + std::to_string(a.size()) + " rows) and '" + engine_b + "' (" +
                     std::to_string(b.size()) +
                     " rows); label the same spec with both --backend values into one directory");
  return out;
}

std::string label_agreement_markdown(const LabelAgreement& g, std::size_t min_object_pairs) {
  const LabelConfusion& c = g.overall;
  const std::string& a = g.engine_a;
  const std::string& b = g.engine_b;
  std::string md;
  md += std::to_string(c.pairs()) + " paired grasps in " + std::to_string(g.scenes) +
        " scenes (unpaired: " + std::to_string(g.unpaired_a) + " " + a + ", " +
        std::to_string(g.unpaired_b) + " " + b + ").\n\n";
  md += "| " + a + " \\ " + b + " | success | failure |\n|---|---:|---:|\n";
  md += "| success | " + std::to_string(c.counts[1][1]) + " | " + std::to_string(c.counts[1][0]) +
        " |\n";
  md += "| failure | " + std::to_string(c.counts[0][1]) + " | " + std::to_string(c.counts[0][0]) +
        " |\n\n";
  md += "Agreement " + fixed(100.0 * c.agreement(), 1) + " %, Cohen's kappa " +
        fixed(c.kappa(), 2) + "; the same outcome type in " + std::to_string(g.same_outcome) +
        " of " + std::to_string(c.pairs()) + ".\n\n";
  md += "| " + a + " outcome | grasps | " + b + " gives the same label | " + b +
        " outcome types |\n|---|---:|---:|---|\n";
  for (const auto& [outcome, o] : g.by_outcome_a) {
    std::string types;
    for (const auto& [t, n] : o.b_outcomes)
      types += (types.empty() ? "" : ", ") + std::to_string(n) + " " + t;
    md += "| " + outcome + " | " + std::to_string(o.pairs) + " | " + std::to_string(o.same_label) +
          " | " + types + " |\n";
  }
  md += "\n| object | pairs | agree | " + a + " holds | " + b +
        " holds | kappa |\n|---|---:|---:|---:|---:|---:|\n";
  for (const auto& [object, oc] : g.by_object) {
    const std::size_t n = oc.pairs();
    md += "| " + (object.empty() ? std::string("(unknown)") : object) + " | " + std::to_string(n) +
          " | " + std::to_string(oc.counts[0][0] + oc.counts[1][1]) + " | " +
          std::to_string(oc.counts[1][0] + oc.counts[1][1]) + " | " +
          std::to_string(oc.counts[0][1] + oc.counts[1][1]) + " | " +
          (n >= min_object_pairs ? fixed(oc.kappa(), 2) : std::string("-")) + " |\n";
  }
  return md;
}

std::string label_agreement_json(const LabelAgreement& g) {
  nlohmann::json j = {{"engine_a", g.engine_a},
                      {"engine_b", g.engine_b},
                      {"scenes", g.scenes},
                      {"same_outcome", g.same_outcome},
                      {"unpaired_a", g.unpaired_a},
                      {"unpaired_b", g.unpaired_b},
                      {"overall", confusion_json(g.overall)}};
  nlohmann::json outcomes = nlohmann::json::object();
  for (const auto& [outcome, o] : g.by_outcome_a)
    outcomes[outcome] = {
        {"pairs", o.pairs}, {"same_label", o.same_label}, {"b_outcomes", o.b_outcomes}};
  j["by_outcome_a"] = outcomes;
  nlohmann::json objects = nlohmann::json::object();
  for (const auto& [object, oc] : g.by_object) objects[object] = confusion_json(oc);
  j["by_object"] = objects;
  return j.dump(2);
}

}  // namespace nbvgrasp::grasp
