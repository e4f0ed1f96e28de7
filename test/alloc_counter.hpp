#pragma once
// Counting every heap allocation of the calling thread (build-notes §7.2), for test binaries
// that prove a real-time path allocation-free.
//
// Include this header in exactly ONE translation unit of a test executable: it replaces every
// global operator new/delete and malloc, calloc, realloc, free, posix_memalign and
// aligned_alloc, forwarding to glibc's __libc_* entry points. Calls from the shared libraries
// (libtandem, KDL, libstdc++, Eigen's aligned_malloc) bind to these definitions, so a
// thread-local counter sees every heap allocation made while a CountScope is alive.
// (The same scheme as test/filter/test_no_alloc.cpp.) Not for sanitizer builds.
#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <new>
// The compilers' own declaration of posix_memalign (clang's mm_malloc.h, which Eigen's SIMD
// headers include, has no noexcept) must come before this file's definition: clang refuses a
// redeclaration that drops the definition's exception specification.
#if __has_include(<mm_malloc.h>)
#include <mm_malloc.h>
#endif

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void __libc_free(void*);
void* __libc_memalign(std::size_t, std::size_t);
}

namespace {
thread_local std::size_t g_allocs = 0;
thread_local bool g_counting = false;
// Process-wide counter (every thread, e.g. the filter's worker thread) while g_all_counting.
std::atomic<std::size_t> g_all_allocs{0};
std::atomic<bool> g_all_counting{false};
inline void note() {
  if (g_counting) ++g_allocs;
  if (g_all_counting.load(std::memory_order_relaxed)) g_all_allocs.fetch_add(1, std::memory_order_relaxed);
}
void* aligned(std::size_t n, std::size_t al) {
  note();
  return __libc_memalign(al, n == 0 ? 1 : n);
}
void* checked(void* p) {
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
}  // namespace

extern "C" {
void* malloc(std::size_t n) noexcept {
  note();
  return __libc_malloc(n);
}
void* calloc(std::size_t k, std::size_t n) noexcept {
  note();
  return __libc_calloc(k, n);
}
void* realloc(void* p, std::size_t n) noexcept {
  note();
  return __libc_realloc(p, n);
}
void free(void* p) noexcept { __libc_free(p); }
int posix_memalign(void** out, std::size_t al, std::size_t n) noexcept {
  note();
  *out = __libc_memalign(al, n);
  return *out != nullptr ? 0 : ENOMEM;
}
void* aligned_alloc(std::size_t al, std::size_t n) noexcept {
  note();
  return __libc_memalign(al, n);
}
}

void* operator new(std::size_t n) { return checked(malloc(n == 0 ? 1 : n)); }
void* operator new[](std::size_t n) { return checked(malloc(n == 0 ? 1 : n)); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { return malloc(n == 0 ? 1 : n); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { return malloc(n == 0 ? 1 : n); }
void* operator new(std::size_t n, std::align_val_t al) { return checked(aligned(n, static_cast<std::size_t>(al))); }
void* operator new[](std::size_t n, std::align_val_t al) { return checked(aligned(n, static_cast<std::size_t>(al))); }
void* operator new(std::size_t n, std::align_val_t al, const std::nothrow_t&) noexcept {
  return aligned(n, static_cast<std::size_t>(al));
}
void* operator new[](std::size_t n, std::align_val_t al, const std::nothrow_t&) noexcept {
  return aligned(n, static_cast<std::size_t>(al));
}
void operator delete(void* p) noexcept { free(p); }
void operator delete[](void* p) noexcept { free(p); }
void operator delete(void* p, std::size_t) noexcept { free(p); }
void operator delete[](void* p, std::size_t) noexcept { free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { free(p); }
void operator delete(void* p, std::align_val_t) noexcept { free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { free(p); }

namespace tandem::test {

/// Counts the heap allocations of this thread while alive.
class CountScope {
 public:
  CountScope() {
    g_allocs = 0;
    g_counting = true;
  }
  ~CountScope() { g_counting = false; }
  std::size_t count() const { return g_allocs; }
};

/// Counts the heap allocations of all threads while alive.
class CountAllScope {
 public:
  CountAllScope() {
    g_all_allocs = 0;
    g_all_counting = true;
  }
  ~CountAllScope() { g_all_counting = false; }
  std::size_t count() const { return g_all_allocs.load(); }
};

// Lets pointers escape so that -O2 cannot remove a malloc/free or new/delete pair.
inline void* volatile alloc_sink = nullptr;

}  // namespace tandem::test
