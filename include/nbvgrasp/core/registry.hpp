#pragma once

// Name -> factory tables behind the run-time choices of policies, 2D detectors, grasp detectors and
// physics engines. Entries are added by explicit register_*() calls (never by static initialisers,
// which static libraries drop); each module keeps its own register/make/names functions and their
// messages, on top of one Registry.

#include <map>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

namespace nbvgrasp {

/// A thread-safe table of named factories (any copyable callable type). The names are sorted.
template <class Factory>
class Registry {
 public:
  /// Adds `name`, or replaces the factory registered under it.
  void add(const std::string& name, Factory factory) {
    std::lock_guard<std::mutex> lock(mutex_);
    factories_[name] = std::move(factory);
  }

  /// The factory registered under `name`; an empty (default-constructed) Factory when none is.
  Factory find(const std::string& name) const {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = factories_.find(name);
    return it == factories_.end() ? Factory() : it->second;
  }

  /// Every registered name, sorted.
  std::vector<std::string> names() const {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<std::string> out;
    out.reserve(factories_.size());
    for (const auto& kv : factories_) out.push_back(kv.first);
    return out;
  }

  /// The registered names joined by ", " ("" when none is registered), for messages.
  std::string joined_names() const {
    std::string out;
    for (const std::string& n : names()) out += (out.empty() ? "" : ", ") + n;
    return out;
  }

 private:
  mutable std::mutex mutex_;
  std::map<std::string, Factory> factories_;
};

}  // namespace nbvgrasp
