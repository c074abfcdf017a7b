#include "nbvgrasp/experiment/grasp_model_report.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::experiment {
namespace {

using json = nlohmann::ordered_json;

std::string fixed(double x, int digits) {
  if (!std::isfinite(x)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, x);
  return buf;
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::trunc);
  out << text;
  out.close();
  if (!out) throw InputError(path + ": cannot write");
}

// Same look as the experiment report's plots (src/records/report.cpp); colours are BGR.
const cv::Scalar kWhite(255, 255, 255), kBlack(0, 0, 0), kGrid(220, 220, 220), kText(40, 40, 40);
const cv::Scalar kPalette[] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44}, {40, 39, 214}};
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

void put(cv::Mat& img, const std::string& s, cv::Point p, double scale = 0.45,
         const cv::Scalar& c = kText) {
  cv::putText(img, s, p, kFont, scale, c, 1, cv::LINE_AA);
}

}  // namespace

std::string grasp_model_metrics_json(const std::vector<grasp::ScorerMetrics>& scorers,
                                     const GraspModelReportInfo& info) {
  json j;
  j["model"] = info.model_path;
  j["data"] = info.data_dirs;
  j["engine"] = info.engine.empty() ? json(nullptr) : json(info.engine);
  j["kind"] = info.kind.empty() ? json(nullptr) : json(info.kind);
  json arr = json::array();
  for (const grasp::ScorerMetrics& m : scorers) {
    json s;
    s["name"] = m.name;
    s["rows"] = m.rows;
    s["positives"] = m.positives;
    s["auc"] = m.auc;  // NaN (one class only) is written as null
    s["brier"] = m.brier;
    s["best_grasp_precision"] = m.best_grasp.precision;
    s["best_grasp_hits"] = m.best_grasp.hits;
    s["scenes"] = m.best_grasp.groups;
    json bins = json::array();
    for (const grasp::ReliabilityBin& b : m.reliability)
      bins.push_back({{"lower", b.lower},
                      {"upper", b.upper},
                      {"count", b.count},
                      {"mean_predicted", b.mean_predicted},
                      {"observed_frequency", b.observed_frequency}});
    s["reliability"] = bins;
    arr.push_back(s);
  }
  j["scorers"] = arr;
  return j.dump(2) + "\n";
}

std::string grasp_model_summary_markdown(const std::vector<grasp::ScorerMetrics>& scorers,
                                         const GraspModelReportInfo& info) {
  std::ostringstream md;
  md << "# Grasp quality: learned model vs analytic\n\n";
  md << "- model: `" << info.model_path << "`\n";
  for (const std::string& d : info.data_dirs) md << "- data: `" << d << "`\n";
  md << "- engine: " << (info.engine.empty() ? "all" : info.engine) << "\n";
  md << "- scene kind: " << (info.kind.empty() ? "all" : info.kind) << "\n\n";
  md << "| scorer | rows | positives | AUC | Brier | best-grasp precision | scenes |\n";
  md << "|---|---:|---:|---:|---:|---:|---:|\n";
  for (const grasp::ScorerMetrics& m : scorers)
    md << "| " << m.name << " | " << m.rows << " | " << m.positives << " | " << fixed(m.auc, 3)
       << " | " << fixed(m.brier, 3) << " | " << fixed(m.best_grasp.precision, 3) << " ("
       << m.best_grasp.hits << "/" << m.best_grasp.groups << ") | " << m.best_grasp.groups
       << " |\n";
  md << "\nAUC: ROC area (ties average ranks). Brier: mean (score - label)^2, lower is better. "
        "Best-grasp precision: per scene and engine, is the top-scored candidate a success. "
        "Calibration: reliability.png, bins in metrics.json.\n";
  return md.str();
}

void plot_reliability(const std::vector<grasp::ScorerMetrics>& scorers, const std::string& path) {
  const int left = 70, top = 64, size = 420, legend_w = 150;
  cv::Mat img(top + size + 70, left + size + legend_w + 40, CV_8UC3, kWhite);
  put(img, "Reliability: observed success frequency vs predicted", {10, 28}, 0.6, kBlack);
  auto to_x = [&](double v) { return left + static_cast<int>(std::lround(v * size)); };
  auto to_y = [&](double v) { return top + size - static_cast<int>(std::lround(v * size)); };
  for (int t = 0; t <= 10; ++t) {
    const double v = t / 10.0;
    cv::line(img, {to_x(v), top}, {to_x(v), top + size}, kGrid, 1);
    cv::line(img, {left, to_y(v)}, {left + size, to_y(v)}, kGrid, 1);
    if (t % 2 == 0) {
      put(img, fixed(v, 1), {to_x(v) - 10, top + size + 18});
      put(img, fixed(v, 1), {left - 34, to_y(v) + 5});
    }
  }
  cv::rectangle(img, {left, top}, {left + size, top + size}, kBlack, 1);
  cv::line(img, {to_x(0), to_y(0)}, {to_x(1), to_y(1)}, kBlack, 1, cv::LINE_AA);
  put(img, "mean predicted", {left + size / 2 - 50, top + size + 45});
  put(img, "observed", {8, top - 10});
  int legend_y = top + 20;
  for (std::size_t s = 0; s < scorers.size(); ++s) {
    const cv::Scalar c = kPalette[s % 4];
    bool have_prev = false;
    cv::Point prev;
    for (const grasp::ReliabilityBin& b : scorers[s].reliability) {
      if (b.count == 0) continue;
      const cv::Point p(to_x(b.mean_predicted), to_y(b.observed_frequency));
      // Marker area grows with the bin's share of the rows.
      const double share = static_cast<double>(b.count) / std::max<std::size_t>(scorers[s].rows, 1);
      cv::circle(img, p, 3 + static_cast<int>(std::lround(6.0 * std::sqrt(share))), c, cv::FILLED,
                 cv::LINE_AA);
      if (have_prev) cv::line(img, prev, p, c, 2, cv::LINE_AA);
      prev = p;
      have_prev = true;
    }
    cv::line(img, {left + size + 15, legend_y - 4}, {left + size + 35, legend_y - 4}, c, 2);
    put(img, scorers[s].name, {left + size + 42, legend_y});
    legend_y += 22;
  }
  if (!cv::imwrite(path, img)) throw InputError(path + ": cannot write the plot");
}

void write_grasp_model_report(const std::vector<grasp::ScorerMetrics>& scorers,
                              const GraspModelReportInfo& info, const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(dir + ": cannot create the report directory (" + ec.message() + ")");
  const std::filesystem::path d(dir);
  write_text((d / "metrics.json").string(), grasp_model_metrics_json(scorers, info));
  write_text((d / "summary.md").string(), grasp_model_summary_markdown(scorers, info));
  plot_reliability(scorers, (d / "reliability.png").string());
}

void write_grasp_predictions(const grasp::GraspDataset& data, const std::vector<double>& model,
                             const std::string& path) {
  if (model.size() != data.rows())
    throw InputError("predictions: " + std::to_string(model.size()) + " scores for " +
                     std::to_string(data.rows()) + " rows");
  std::ofstream out(path, std::ios::binary);
  if (!out) throw InputError(path + ": cannot be written");
  out << "scene,engine,candidate,object,kind,outcome,label,model,analytic\n";
  char buf[64];
  for (std::size_t i = 0; i < data.rows(); ++i) {
    out << data.groups[i] << ',' << data.engines[i] << ',' << data.candidates[i] << ','
        << data.objects[i] << ',' << data.kinds[i] << ',' << data.outcomes[i] << ','
        << data.labels[i];
    std::snprintf(buf, sizeof(buf), ",%.9g,%.9g\n", model[i], data.analytic_quality[i]);
    out << buf;
  }
  if (!out) throw InputError(path + ": could not be written completely");
}

}  // namespace nbvgrasp::experiment
