#pragma once

// Writing a command's text outputs (summaries, reports) with errors that name the file.

#include <filesystem>
#include <fstream>
#include <string>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::cli {

/// Writes `text` to `path` (replacing it); throws InputError naming the file when it cannot be
/// opened or written.
inline void write_text(const std::filesystem::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw InputError(path.string() + ": cannot open for writing");
  f << text;
  if (!f) throw InputError(path.string() + ": write failed");
}

}  // namespace nbvgrasp::cli
