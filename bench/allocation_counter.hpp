// Counts the heap allocations of a benchmark program, to check "no allocation per frame in steady
// state". Include it in exactly one translation unit of the program (each bench is one file): it
// replaces the global operator new/delete.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <new>

namespace segcat::bench {
inline std::atomic<std::int64_t> g_allocations{0};
}  // namespace segcat::bench

// GCC mistakes the replaced operator new/delete pair below for a mismatch.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t size) {
  segcat::bench::g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
