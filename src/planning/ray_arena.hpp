#pragma once

#include <cstddef>

namespace nbvgrasp::planning {

/// Memory for InformationGain's ray cache: one anonymous mapping of `capacity` bytes, handed out
/// front to back. Only the pages in use are backed, by transparent huge pages where the kernel
/// offers them: the cache of one decision touches about 12 MiB, which in 4 KiB pages costs more in
/// page faults than the traversals it saves (docs/PERFORMANCE.md, "Measurements behind the code").
class RayArena {
 public:
  /// Reserves address space only; throws std::bad_alloc when the mapping fails.
  explicit RayArena(std::size_t capacity);
  ~RayArena();
  RayArena(const RayArena&) = delete;
  RayArena& operator=(const RayArena&) = delete;

  std::byte* base() const { return base_; }
  std::size_t used() const { return used_; }
  std::size_t room() const { return capacity_ - used_; }
  /// The first free byte (8-byte aligned): writers fill from here, then commit() what they wrote.
  std::byte* top() const { return base_ + used_; }
  /// Marks `bytes` from top() as used (rounded up to 8); must fit in room().
  void commit(std::size_t bytes);
  /// Forgets everything and gives the used pages back to the system.
  void clear();

 private:
  std::byte* base_ = nullptr;
  std::size_t capacity_ = 0;
  std::size_t used_ = 0;
};

}  // namespace nbvgrasp::planning
