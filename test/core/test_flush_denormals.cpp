// tandem::FlushDenormals: inside the scope subnormal results are flushed to zero and subnormal
// inputs read as zero; on leaving it the caller's control word is back bit for bit (nested
// scopes too). Skipped where the architecture has no such control.
#include <gtest/gtest.h>

#include <cmath>

#include "tandem/core/flush_denormals.hpp"

namespace {
volatile double g_tiny = 1e-300;  // volatile: computed at run time, under the current mode
volatile double g_sub = 1e-310;   // a subnormal
double product() { return g_tiny * 1e-10; }  // 1e-310: subnormal
double sum_sub() { return g_sub + 0.0; }
}  // namespace

TEST(FlushDenormals, FlushesInsideTheScopeAndRestoresTheCallersState) {
#if !defined(TANDEM_FTZ_X86) && !defined(TANDEM_FTZ_ARM64)
  GTEST_SKIP() << "no flush-to-zero control on this architecture";
#endif
  ASSERT_FALSE(tandem::FlushDenormals::enabled()) << "the test runner starts with gradual underflow";
  EXPECT_EQ(std::fpclassify(product()), FP_SUBNORMAL);
  const auto before = tandem::FlushDenormals::control();  // with the status flags product() raised
  {
    const tandem::FlushDenormals ftz;
    EXPECT_TRUE(tandem::FlushDenormals::enabled());
    EXPECT_EQ(product(), 0.0);  // FTZ
#if defined(TANDEM_FTZ_X86)
    EXPECT_EQ(sum_sub(), 0.0);  // DAZ (AArch64's FZ flushes inputs as well)
#endif
    {
      const tandem::FlushDenormals nested;
      EXPECT_TRUE(tandem::FlushDenormals::enabled());
    }
    EXPECT_TRUE(tandem::FlushDenormals::enabled()) << "the inner scope restored the outer one's state";
  }
  EXPECT_EQ(tandem::FlushDenormals::control(), before);
  EXPECT_FALSE(tandem::FlushDenormals::enabled());
  EXPECT_EQ(std::fpclassify(product()), FP_SUBNORMAL);
  EXPECT_EQ(sum_sub(), 1e-310);
}
