// Shards (--shard k/N) and the output file each one writes.
#include <filesystem>
#include <string>

#include "nbvgrasp/core/errors.hpp"
#include "nbvgrasp/experiment/experiment.hpp"

namespace nbvgrasp::experiment {

Shard parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  auto bad = [&]() -> Shard {
    throw InputError("--shard '" + text + "': expected k/N with 1 <= k <= N (e.g. 3/10)");
  };
  if (slash == std::string::npos) return bad();
  const std::string k = text.substr(0, slash), n = text.substr(slash + 1);
  if (k.empty() || n.empty() || k.find_first_not_of("0123456789") != std::string::npos ||
      n.find_first_not_of("0123456789") != std::string::npos || k.size() > 9 || n.size() > 9)
    return bad();
  Shard s;
  s.index = std::stoi(k);
  s.count = std::stoi(n);
  if (s.count < 1 || s.index < 1 || s.index > s.count) return bad();
  return s;
}

std::string experiment_output_path(const std::string& out_dir, const std::string& name,
                                   const Shard& shard) {
  const std::string file = shard.count == 1 ? name + ".jsonl"
                                            : name + ".shard-" + std::to_string(shard.index) +
                                                  "-of-" + std::to_string(shard.count) + ".jsonl";
  return (std::filesystem::path(out_dir) / file).string();
}

}  // namespace nbvgrasp::experiment
