#pragma once
// Replaces global operator new for ONE test binary (include from exactly one .cpp) and counts
// allocations made by threads that called count_this_thread(), while counting is switched on.
// GCC may flag free() in the replaced operator delete as "mismatched" with inlined library code
// that it sees calling operator new; the pair below is consistent (malloc / free).
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <new>

namespace trolley::testing::alloc {
inline std::atomic<bool> g_on{false};
inline std::atomic<uint64_t> g_count{0};
inline thread_local bool t_counted = false;
inline void count_this_thread() { t_counted = true; }
}  // namespace trolley::testing::alloc

namespace trolley::testing::alloc {
inline void* counted_malloc(std::size_t n) {
  if (t_counted && g_on.load(std::memory_order_relaxed)) g_count.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n ? n : 1);
}
}  // namespace trolley::testing::alloc

// Every non-aligned form, so that no allocation reaches the sanitizer's own operator new and is
// then released through ours (ASan would report an alloc-dealloc mismatch).
void* operator new(std::size_t n) {
  if (void* p = trolley::testing::alloc::counted_malloc(n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  if (void* p = trolley::testing::alloc::counted_malloc(n)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return trolley::testing::alloc::counted_malloc(n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return trolley::testing::alloc::counted_malloc(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
