#pragma once

// Helper for tests that run the nbvgrasp executable.

#include <sys/wait.h>
#include <array>
#include <cstdio>
#include <string>

namespace nbvgrasp::test {

struct CommandResult {
  int exit_code = -1;
  std::string output;  ///< stdout and stderr together
};

/// Runs `nbvgrasp <args>` through the shell and captures its output.
inline CommandResult run_cli(const std::string& args) {
  const std::string cmd = std::string(NBVGRASP_TEST_BINARY) + " " + args + " 2>&1";
  CommandResult result;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return result;
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), buf.size(), pipe)) result.output += buf.data();
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

}  // namespace nbvgrasp::test
