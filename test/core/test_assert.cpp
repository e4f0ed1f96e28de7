// TANDEM_ASSERT (core/assert.hpp), both tiers in one translation unit whatever the build type:
// the header follows NDEBUG at each inclusion (as <cassert> does), so the functions below are
// compiled once with NDEBUG defined (Release: the condition is not evaluated) and once without
// (Debug: a false condition aborts with file:line and the message).
#include <gtest/gtest.h>

#include <string>

// ---- the Release tier ----
#ifndef NDEBUG
#define NDEBUG
#define TANDEM_TEST_NDEBUG_WAS_UNSET
#endif
#include "tandem/core/assert.hpp"

namespace {

// The condition has a side effect: compiled out, it never runs.
int release_evaluations() {
  int evaluated = 0;
  TANDEM_ASSERT(++evaluated > 100, "never evaluated under NDEBUG");
  TANDEM_ASSERT(++evaluated == 1, "never evaluated under NDEBUG");
  return evaluated;
}

}  // namespace

// ---- the Debug tier ----
#undef NDEBUG
#include "tandem/core/assert.hpp"

namespace {

int debug_evaluations() {
  int evaluated = 0;
  TANDEM_ASSERT(++evaluated == 1, "evaluated once");
  TANDEM_ASSERT(++evaluated == 2, "evaluated once more");
  return evaluated;
}

void debug_violation(int sub_updates) {
  TANDEM_ASSERT(sub_updates >= 1 && sub_updates <= 64, "sub-updates outside [1, 64]");
}

}  // namespace

// Restore the build's setting for anything after this point (gtest's macros do not care).
#ifndef TANDEM_TEST_NDEBUG_WAS_UNSET
#define NDEBUG
#endif

TEST(Assert, CompiledOutUnderNdebugTheConditionIsNotEvaluated) { EXPECT_EQ(release_evaluations(), 0); }

TEST(Assert, LiveWithoutNdebugTheConditionIsEvaluatedOnce) { EXPECT_EQ(debug_evaluations(), 2); }

TEST(Assert, LiveWithoutNdebugAFalseConditionAbortsWithFileLineAndMessage) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  debug_violation(1);  // holds: returns
  debug_violation(64);
  EXPECT_DEATH(debug_violation(65),
               "test_assert\\.cpp:[0-9]+: tandem assertion failed: sub-updates outside \\[1, 64\\] "
               "\\(sub_updates >= 1 && sub_updates <= 64\\)");
  EXPECT_DEATH(debug_violation(0), "tandem assertion failed: sub-updates outside");
}
