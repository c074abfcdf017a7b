#pragma once

// The experiment's output files (POSIX): which files of an output folder belong to an experiment,
// and the one this run appends to, locked against a second run.

#include <cstddef>
#include <string>
#include <vector>

namespace nbvgrasp::experiment::detail {

/// Output files of experiment `name` in `dir` whose finished keys count: <name>.jsonl and every
/// shard file, sorted.
std::vector<std::string> experiment_files(const std::string& dir, const std::string& name);

/// The results file of this run, opened for appending (created when missing) and locked with an
/// exclusive flock for the object's lifetime. Every failure throws InputError naming the file.
class AppendedResults {
 public:
  explicit AppendedResults(std::string path);
  ~AppendedResults();
  AppendedResults(const AppendedResults&) = delete;
  AppendedResults& operator=(const AppendedResults&) = delete;

  /// Cuts the file to `bytes` (a torn last line of an interrupted run).
  void truncate(std::size_t bytes);
  /// Appends `data` whole (retrying short writes); `fsync` waits for the disk too.
  void append(const std::string& data, bool fsync);

 private:
  std::string path_;
  int fd_ = -1;
};

}  // namespace nbvgrasp::experiment::detail
