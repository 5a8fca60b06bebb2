#pragma once
// Cache-line-aligned arrays for the per-particle data of the hot loops: the vectorised loops
// (part D's integration, the wall candidates) load and store 64-byte vectors from the start of
// each thread's range; from a 16-byte-aligned heap block (what std::vector's allocator gives)
// most of those straddle two cache lines.
#include <cstddef>
#include <new>
#include <vector>

namespace millsim::dem {

template <class T, std::size_t Align = 64>
struct AlignedAllocator {
  using value_type = T;
  AlignedAllocator() noexcept = default;
  template <class U>
  AlignedAllocator(const AlignedAllocator<U, Align>&) noexcept {}
  T* allocate(std::size_t n) { return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t{Align})); }
  void deallocate(T* p, std::size_t n) noexcept { ::operator delete(p, n * sizeof(T), std::align_val_t{Align}); }
  template <class U>
  struct rebind {
    using other = AlignedAllocator<U, Align>;
  };
  friend bool operator==(const AlignedAllocator&, const AlignedAllocator&) noexcept { return true; }
};

template <class T>
using AlignedVector = std::vector<T, AlignedAllocator<T>>;

}  // namespace millsim::dem
