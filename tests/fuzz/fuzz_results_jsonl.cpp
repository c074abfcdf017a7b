// libFuzzer target: experiment result files (JSONL) read by `nbvgrasp report`: build_report, the
// Markdown/CSV/JSON tables and the PNG plots.

#include <cstdint>
#include <string>

#include "fuzz_util.hpp"
#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/records/report.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace nbvgrasp;
  const std::string path = fuzz::write_input("results.jsonl", data, size);
  try {
    const records::Report report = records::build_report({path});
    std::size_t trials = 0;
    for (const auto& g : report.groups) {
      fuzz::require(g.success + g.abort + g.grasp_failure + g.physics_error + g.error == g.trials,
                    "outcome counts add up to the trials");
      trials += g.trials;
    }
    fuzz::require(trials == report.records, "every record is in one group");
    (void)records::report_markdown(report);
    (void)records::report_csv(report);
    (void)records::report_json(report);
    (void)records::write_report(report, fuzz::scratch_dir() + "/report");
  } catch (const Error&) {
  }
  return 0;
}
