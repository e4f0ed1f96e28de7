#pragma once
/// @file
/// Flush-to-zero and denormals-are-zero for the scope of a real-time computation.
///
/// The moment matching of a belief far from the training data computes with exponentials of
/// −700 and below: subnormal numbers, which x86 processors handle in microcode at ~100× the cost
/// of a normal operation (issue 17 measured a filter step 11× slower). With FTZ (results that
/// would be subnormal become 0) and DAZ (subnormal inputs read as 0) the step's cost no longer
/// depends on where the belief is; the values lost are below 2.2e-308, far under the kernels'
/// precision (docs/filter.md "Bounded step time").
///
/// FlushDenormals sets both in the calling thread and restores the caller's floating-point
/// control state on destruction, so library entry points (filter::moments, the C API) leave the
/// caller's thread as they found it. set_flush_denormals() sets them for good (the threads tandem
/// owns: the filter's worker thread). x86-64 (SSE MXCSR bits 15 and 6) and AArch64 (FPCR.FZ);
/// elsewhere both are no-ops and enabled() is false.

#include <cstdint>

#if defined(__SSE__) || defined(__x86_64__)
#include <xmmintrin.h>
#define TANDEM_FTZ_X86 1
#elif defined(__aarch64__)
#define TANDEM_FTZ_ARM64 1
#endif

namespace tandem {

class FlushDenormals {
 public:
  FlushDenormals() noexcept : saved_(read()) { write(saved_ | kBits); }
  ~FlushDenormals() { write(saved_); }
  FlushDenormals(const FlushDenormals&) = delete;
  FlushDenormals& operator=(const FlushDenormals&) = delete;

  /// True when the calling thread currently flushes subnormals (both bits set).
  static bool enabled() noexcept { return kBits != 0 && (read() & kBits) == kBits; }
  /// The calling thread's control word (MXCSR, FPCR; 0 where unsupported), for tests.
  static std::uint64_t control() noexcept { return read(); }

 private:
#if defined(TANDEM_FTZ_X86)
  static constexpr std::uint64_t kBits = 0x8040;  // MXCSR FTZ (bit 15) | DAZ (bit 6)
  static std::uint64_t read() noexcept { return _mm_getcsr(); }
  static void write(std::uint64_t v) noexcept { _mm_setcsr(static_cast<unsigned>(v)); }
#elif defined(TANDEM_FTZ_ARM64)
  static constexpr std::uint64_t kBits = 1ull << 24;  // FPCR.FZ (inputs and outputs)
  static std::uint64_t read() noexcept {
    std::uint64_t v;
    __asm__ __volatile__("mrs %0, fpcr" : "=r"(v));
    return v;
  }
  static void write(std::uint64_t v) noexcept { __asm__ __volatile__("msr fpcr, %0" : : "r"(v)); }
#else
  static constexpr std::uint64_t kBits = 0;
  static std::uint64_t read() noexcept { return 0; }
  static void write(std::uint64_t) noexcept {}
#endif
  std::uint64_t saved_;
  friend void set_flush_denormals() noexcept;
};

/// FTZ and DAZ on in the calling thread for good (a thread tandem creates and owns).
inline void set_flush_denormals() noexcept { FlushDenormals::write(FlushDenormals::read() | FlushDenormals::kBits); }

}  // namespace tandem
