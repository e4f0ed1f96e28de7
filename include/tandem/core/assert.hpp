/// @file
/// The debug tier of tandem's checks: TANDEM_ASSERT(condition, message) states an invariant of
/// tandem's own code (a size the constructor fixed, an index the code computed, a property a
/// step has just established), never a property of an input.
///
/// Two tiers (STYLE.md §2, practice 6):
///  - inputs from outside are checked where they enter, always, by `require()` (core/error.hpp)
///    or a returned status; a bad input is the caller's error and gets a message;
///  - TANDEM_ASSERT checks what tandem itself guarantees. It is compiled out when NDEBUG is
///    defined (the Release build, the sanitizer build): the condition is then not evaluated, so
///    an assertion may cost what it likes. Without NDEBUG (a Debug build, the fuzz build) a false
///    condition prints "<file>:<line>: tandem assertion failed: <message> (<condition>)" to
///    stderr and aborts: a broken invariant is a bug in tandem, with no caller to tell.
///
/// The condition of a compiled-out assertion is still parsed and type-checked (inside an
/// unevaluated sizeof), so it cannot rot and the variables it names count as used.
///
/// Like <cassert>, the macro follows NDEBUG as it is at each inclusion of this header (the macro
/// part is outside the include guard), so a test translation unit can `#undef NDEBUG` and
/// include it to get live assertions in a Release build.

#ifndef TANDEM_CORE_ASSERT_HPP
#define TANDEM_CORE_ASSERT_HPP

#include <cstdio>
#include <cstdlib>

namespace tandem::detail {

/// Prints where and what, then aborts. Out of the fast path: only reached on a broken invariant.
[[noreturn]] inline void assertion_failed(const char* condition, const char* message, const char* file,
                                          int line) noexcept {
  std::fprintf(stderr, "%s:%d: tandem assertion failed: %s (%s)\n", file, line, message, condition);
  std::fflush(stderr);
  std::abort();
}

}  // namespace tandem::detail

#endif  // TANDEM_CORE_ASSERT_HPP

#undef TANDEM_ASSERT
#ifdef NDEBUG
#define TANDEM_ASSERT(condition, message) static_cast<void>(sizeof(static_cast<bool>(condition) ? 1 : 0))
#else
#define TANDEM_ASSERT(condition, message)                                                           \
  (static_cast<bool>(condition) ? static_cast<void>(0)                                              \
                                : ::tandem::detail::assertion_failed(#condition, message, __FILE__, __LINE__))
#endif
