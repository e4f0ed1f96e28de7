// χ² survival function and upper quantiles against closed forms (k = 2: e^{−x/2}; k = 1:
// erfc), numerical integration of the density, and tabulated critical values.
#include <gtest/gtest.h>

#include <cmath>

#include "tandem/core/chi_square.hpp"
#include "tandem/core/error.hpp"

TEST(ChiSquare, ClosedFormsForOneAndTwoDegrees) {
  for (double x : {0.01, 0.5, 3.0, 20.0, 60.0}) {
    EXPECT_NEAR(tandem::chi_square_survival(x, 2), std::exp(-0.5 * x), 1e-15 + 1e-13 * std::exp(-0.5 * x));
    EXPECT_NEAR(tandem::chi_square_survival(x, 1), std::erfc(std::sqrt(0.5 * x)), 1e-15);
  }
  for (double a : {0.5, 0.05, 1e-3, 1e-6}) EXPECT_NEAR(tandem::chi_square_quantile_upper(a, 2), -2.0 * std::log(a), 1e-9);
}

TEST(ChiSquare, SurvivalMatchesIntegratedDensity) {
  for (int k : {1, 3, 4, 5, 6, 7}) {
    const double c = 1.0 / (std::pow(2.0, 0.5 * k) * std::tgamma(0.5 * k));
    for (double x : {0.7, 3.0, 9.0}) {
      // P(X ≤ x) by Simpson's rule on [0, x] in u = √t: the density c t^{k/2−1} e^{−t/2} dt is
      // 2c u^{k−1} e^{−u²/2} du, without the singularity of k = 1 at 0.
      const int n = 4000;
      const double U = std::sqrt(x);
      double s = 0;
      for (int i = 0; i <= n; ++i) {
        const double u = U * i / n, w = (i == 0 || i == n) ? 1 : (i % 2 ? 4 : 2);
        s += w * 2.0 * c * std::pow(u, k - 1) * std::exp(-0.5 * u * u);
      }
      EXPECT_NEAR(tandem::chi_square_survival(x, k), 1.0 - s * U / (3 * n), 1e-9) << k << " " << x;
    }
  }
}

TEST(ChiSquare, QuantilesMatchTables) {
  // Upper critical values (standard tables, e.g. NIST/SEMATECH e-Handbook 1.3.6.7.4).
  EXPECT_NEAR(tandem::chi_square_quantile_upper(0.05, 1), 3.841, 1e-3);
  EXPECT_NEAR(tandem::chi_square_quantile_upper(0.05, 3), 7.815, 1e-3);
  EXPECT_NEAR(tandem::chi_square_quantile_upper(0.001, 3), 16.266, 1e-3);
  EXPECT_NEAR(tandem::chi_square_quantile_upper(0.01, 7), 18.475, 1e-3);
  EXPECT_NEAR(tandem::chi_square_quantile_upper(0.001, 10), 29.588, 1e-3);
  // The inverse: survival(quantile(a)) = a to a relative 1e-9 far into the tail.
  for (int k : {1, 2, 3, 6, 9})
    for (double a : {0.2, 1e-3, 1e-5, 1e-9})
      EXPECT_NEAR(tandem::chi_square_survival(tandem::chi_square_quantile_upper(a, k), k) / a, 1.0, 1e-9) << k;
}

TEST(ChiSquare, RejectsBadArguments) {
  EXPECT_THROW(tandem::chi_square_quantile_upper(0.0, 3), tandem::Error);
  EXPECT_THROW(tandem::chi_square_quantile_upper(1.0, 3), tandem::Error);
  EXPECT_THROW(tandem::chi_square_quantile_upper(NAN, 3), tandem::Error);
  EXPECT_THROW(tandem::chi_square_quantile_upper(0.01, 0), tandem::Error);
  EXPECT_THROW(tandem::chi_square_survival(1.0, 0), tandem::Error);
}
