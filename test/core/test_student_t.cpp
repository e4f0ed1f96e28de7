// Student-t CDF and quantiles against tabulated values and numerical integration of the density.
#include <gtest/gtest.h>

#include <cmath>

#include "tandem/core/student_t.hpp"

TEST(StudentT, QuantilesMatchTables) {
  // Two-sided 95 % critical values (standard tables).
  EXPECT_NEAR(tandem::student_t_quantile(0.975, 1), 12.7062, 1e-4);
  EXPECT_NEAR(tandem::student_t_quantile(0.975, 2), 4.3027, 1e-4);
  EXPECT_NEAR(tandem::student_t_quantile(0.975, 3), 3.1824, 1e-4);
  EXPECT_NEAR(tandem::student_t_quantile(0.975, 10), 2.2281, 1e-4);
  EXPECT_NEAR(tandem::student_t_quantile(0.975, 39), 2.0227, 1e-4);
  EXPECT_NEAR(tandem::student_t_quantile(0.975, 5000), 1.95996, 1e-4);
}

TEST(StudentT, CdfMatchesIntegratedDensity) {
  for (int nu : {1, 2, 3, 4, 7, 12}) {
    const double c = std::tgamma((nu + 1) / 2.0) / (std::sqrt(nu * M_PI) * std::tgamma(nu / 2.0));
    for (double t : {0.3, 1.0, 2.5}) {
      // Simpson's rule on [0, t], 2000 intervals.
      const int n = 2000;
      double s = 0;
      for (int i = 0; i <= n; ++i) {
        const double x = t * i / n, w = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
        s += w * c * std::pow(1 + x * x / nu, -(nu + 1) / 2.0);
      }
      EXPECT_NEAR(tandem::student_t_two_sided_cdf(t, nu), 2 * s * t / (3 * n), 1e-10) << nu << " " << t;
    }
  }
}
