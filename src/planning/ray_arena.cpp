#include "ray_arena.hpp"

#include <sys/mman.h>

#include <cassert>
#include <new>

namespace nbvgrasp::planning {

namespace {
constexpr std::size_t kAlign = 8;
}

RayArena::RayArena(std::size_t capacity) : capacity_(capacity & ~(kAlign - 1)) {
  if (capacity_ == 0) return;
  void* p = ::mmap(nullptr, capacity_, PROT_READ | PROT_WRITE,
                   MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
  if (p == MAP_FAILED) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
  ::madvise(p, capacity_, MADV_HUGEPAGE);  // advice only: 4 KiB pages where refused
#endif
  base_ = static_cast<std::byte*>(p);
}

RayArena::~RayArena() {
  if (base_) ::munmap(base_, capacity_);
}

void RayArena::commit(std::size_t bytes) {
  const std::size_t rounded = (bytes + kAlign - 1) & ~(kAlign - 1);
  assert(rounded <= room());
  used_ += rounded;
}

void RayArena::clear() {
  if (base_ && used_ > 0) ::madvise(base_, used_, MADV_DONTNEED);
  used_ = 0;
}

}  // namespace nbvgrasp::planning
