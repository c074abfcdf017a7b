#pragma once

// Shared plumbing of the libFuzzer targets: every loader under test reads a file, so each input is
// written into a private temporary folder first. A loader may reject an input only by throwing an
// nbvgrasp::Error; any other exception, a crash, a sanitizer report, a hang or an oversized
// allocation is a finding (see docs/RELIABILITY.md).

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <string>

namespace nbvgrasp::fuzz {

/// A folder unique to this process (libFuzzer's -jobs/-fork run several processes side by side),
/// in /dev/shm when it exists so that the file round trip costs no disk I/O.
inline const std::string& scratch_dir() {
  static const std::string dir = [] {
    const char* base = std::getenv("NBVGRASP_FUZZ_TMP");
    std::string pattern =
        std::string(base && *base ? base : (access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp")) +
        "/nbvgrasp-fuzz-XXXXXX";
    if (!mkdtemp(pattern.data())) {
      std::perror("mkdtemp");
      std::abort();
    }
    return pattern;
  }();
  return dir;
}

/// Writes bytes to scratch_dir()/name and returns the path.
inline std::string write_input(const std::string& name, const std::uint8_t* data,
                               std::size_t size) {
  const std::string path = scratch_dir() + "/" + name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) {
    std::perror(path.c_str());
    std::abort();
  }
  return path;
}

/// An invariant that a successfully loaded value must satisfy; a violation is a finding.
inline void require(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz invariant violated: %s\n", what);
    std::abort();
  }
}

}  // namespace nbvgrasp::fuzz
