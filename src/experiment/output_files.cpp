#include "output_files.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include "nbvgrasp/core/errors.hpp"

namespace nbvgrasp::experiment::detail {
namespace {

namespace fs = std::filesystem;

std::string errno_text() { return std::strerror(errno); }

void write_all(int fd, const std::string& data, const std::string& path) {
  std::size_t written = 0;
  while (written < data.size()) {
    const ssize_t n = ::write(fd, data.data() + written, data.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw InputError(path + ": write failed: " + errno_text());
    }
    written += static_cast<std::size_t>(n);
  }
}

}  // namespace

std::vector<std::string> experiment_files(const std::string& dir, const std::string& name) {
  std::vector<std::string> out;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return out;
  const std::string plain = name + ".jsonl";
  const std::string shard_prefix = name + ".shard-";
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    const std::string f = entry.path().filename().string();
    const bool is_shard = f.size() > shard_prefix.size() + 6 &&
                          f.compare(0, shard_prefix.size(), shard_prefix) == 0 &&
                          f.compare(f.size() - 6, 6, ".jsonl") == 0;
    if (f == plain || is_shard) out.push_back(entry.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

AppendedResults::AppendedResults(std::string path) : path_(std::move(path)) {
  fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd_ < 0) throw InputError(path_ + ": cannot open for appending: " + errno_text());
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const std::string why = errno_text();
    ::close(fd_);
    throw InputError(path_ + ": locked by another running `nbvgrasp experiment` (" + why +
                     "); wait for it or give this run another --out");
  }
}

AppendedResults::~AppendedResults() { ::close(fd_); }

void AppendedResults::truncate(std::size_t bytes) {
  if (::ftruncate(fd_, static_cast<off_t>(bytes)) != 0)
    throw InputError(path_ + ": cannot truncate the torn last line: " + errno_text());
}

void AppendedResults::append(const std::string& data, bool fsync) {
  write_all(fd_, data, path_);
  if (fsync && ::fsync(fd_) != 0) throw InputError(path_ + ": fsync failed: " + errno_text());
}

}  // namespace nbvgrasp::experiment::detail
