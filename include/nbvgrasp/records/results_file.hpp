#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace nbvgrasp::records {

/// Result of reading a JSONL results file.
struct ResultsFile {
  std::vector<std::string> lines;  ///< complete, valid JSON lines (without the newline)
  std::size_t valid_bytes = 0;     ///< offset just past the last complete, valid line
  bool torn_tail = false;          ///< bytes after valid_bytes: a torn or invalid last line
  std::string torn_text;           ///< those bytes (for messages)
};

/// Reads a results file. A last line without newline or with invalid JSON is reported as torn_tail;
/// an invalid line before the last throws InputError "<file>:<line>: ...". A missing file is empty.
ResultsFile read_results_file(const std::string& path);

}  // namespace nbvgrasp::records
