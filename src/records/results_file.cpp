// The JSONL results reader shared by `experiment` (resume) and `report`. Kept apart from the
// experiment runner so that the report (and its fuzz target) do not link the simulator.
#include "nbvgrasp/records/results_file.hpp"

#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::records {

ResultsFile read_results_file(const std::string& path) {
  ResultsFile out;
  std::ifstream in(path, std::ios::binary);
  if (!in) return out;
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string data = buffer.str();
  std::size_t pos = 0;
  std::size_t line_no = 0;
  while (pos < data.size()) {
    ++line_no;
    const std::size_t nl = data.find('\n', pos);
    if (nl == std::string::npos) {  // no trailing newline: the last write did not finish
      out.torn_tail = true;
      out.torn_text = data.substr(pos);
      break;
    }
    const std::string line = data.substr(pos, nl - pos);
    if (line.find_first_not_of(" \t\r") == std::string::npos) {
      pos = nl + 1;
      out.valid_bytes = pos;
      continue;
    }
    const auto parsed = nlohmann::json::parse(line, nullptr, false);
    if (parsed.is_discarded() || !parsed.is_object()) {
      if (nl + 1 >= data.size()) {  // an invalid last line is torn as well
        out.torn_tail = true;
        out.torn_text = data.substr(pos);
        break;
      }
      throw InputError(
          path + ":" + std::to_string(line_no) +
          ": not a valid JSON record (only the last line can be torn by an interrupted run); "
          "fix or remove that line");
    }
    out.lines.push_back(line);
    pos = nl + 1;
    out.valid_bytes = pos;
  }
  return out;
}

}  // namespace nbvgrasp::records
