// Counts every heap allocation of the process while armed: malloc, calloc,
// realloc and the aligned variants are interposed (operator new goes through
// malloc), so Eigen's, Pinocchio's and our own allocations are all seen.
// Include in exactly one translation unit of an executable.
#pragma once

#include <atomic>
#include <cstddef>

extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
}

namespace gtc_alloc {
inline std::atomic<bool> counting{false};
inline std::atomic<long> allocations{0};
inline void count() {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1);
}

// counts heap allocations while alive
class Guard {
 public:
  Guard() {
    allocations = 0;
    counting = true;
  }
  ~Guard() { counting = false; }
  long count() const { return allocations.load(); }
};
}  // namespace gtc_alloc

extern "C" {
void* malloc(size_t n) {
  gtc_alloc::count();
  return __libc_malloc(n);
}
void* calloc(size_t k, size_t n) {
  gtc_alloc::count();
  return __libc_calloc(k, n);
}
void* realloc(void* p, size_t n) {
  gtc_alloc::count();
  return __libc_realloc(p, n);
}
void* memalign(size_t a, size_t n) {
  gtc_alloc::count();
  return __libc_memalign(a, n);
}
void* aligned_alloc(size_t a, size_t n) {
  gtc_alloc::count();
  return __libc_memalign(a, n);
}
int posix_memalign(void** p, size_t a, size_t n) {
  gtc_alloc::count();
  *p = __libc_memalign(a, n);
  return *p ? 0 : 12;
}
}
