/* The CHECK macro of tandem's C99 test programs: report a failed condition with its place and
 * count it; main() returns failures != 0. Include in one translation unit per program. */
#ifndef TANDEM_TEST_C_CHECK_H
#define TANDEM_TEST_C_CHECK_H
#include <stdio.h>

static int failures = 0;
#define CHECK(cond)                                                   \
  do {                                                                \
    if (!(cond)) {                                                    \
      fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond); \
      ++failures;                                                     \
    }                                                                 \
  } while (0)

#endif
