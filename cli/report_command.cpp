#include <iostream>
#include <memory>

#include "commands.hpp"
#include "nbvgrasp/records/report.hpp"

namespace nbvgrasp::cli {
namespace {

struct ReportCliOptions {
  std::vector<std::string> files;
  std::string out;
};

void run_report_command(const ReportCliOptions& o, const GlobalOptions& g) {
  const records::Report report = records::build_report(o.files);
  for (const auto& w : report.warnings) std::cerr << "warning: " << w << "\n";
  if (g.json)
    std::cout << records::report_json(report) << "\n";
  else
    std::cout << records::report_markdown(report);
  if (!o.out.empty()) {
    const auto files = records::write_report(report, o.out);
    if (!g.json)
      for (const auto& f : files) std::cerr << "wrote " << f << "\n";
  }
}

}  // namespace

void register_report_command(CLI::App& app, const GlobalOptions& global) {
  auto opts = std::make_shared<ReportCliOptions>();
  CLI::App* cmd = app.add_subcommand(
      "report",
      "Tables (Markdown, CSV) and plots in the paper's format from experiment JSONL results");
  cmd->add_option("files", opts->files,
                  "Result files (results/*.jsonl; shards may be given together)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", opts->out,
                  "Write report.md, report.csv and the PNG plots into this folder");
  cmd->callback([opts, &global] { run_report_command(*opts, global); });
}

}  // namespace nbvgrasp::cli
