// Counts the heap allocations of a benchmark program, to check "no allocation per frame in steady
// state". Include it in exactly one translation unit of the program (each bench is one file).
//
// It defines the C allocation functions in the executable, which the dynamic linker then binds
// every library's calls to (ELF symbol interposition, as jemalloc or tcmalloc do), and forwards
// them to glibc's own entry points. So operator new (libstdc++ calls malloc), OpenCV's cv::Mat
// buffers (fastMalloc: posix_memalign) and any other library's allocations all count.
#pragma once

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdint>

namespace segcat::bench {
inline std::atomic<std::int64_t> g_allocations{0};
}  // namespace segcat::bench

// Declared noexcept, as glibc's headers declare them in C++ (__THROW).
extern "C" {
// glibc's allocator under its internal names (exported, GLIBC_2.2.5).
void* __libc_malloc(std::size_t size) noexcept;
void* __libc_calloc(std::size_t count, std::size_t size) noexcept;
void* __libc_realloc(void* p, std::size_t size) noexcept;
void* __libc_memalign(std::size_t alignment, std::size_t size) noexcept;

void* malloc(std::size_t size) noexcept {
  segcat::bench::g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) noexcept {
  segcat::bench::g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) noexcept {
  segcat::bench::g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, size);
}
void* memalign(std::size_t alignment, std::size_t size) noexcept {
  segcat::bench::g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  return memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) return EINVAL;
  void* p = memalign(alignment, size);
  if (p == nullptr) return ENOMEM;
  *out = p;
  return 0;
}
}  // extern "C"
