// The kernels' vectorised exp against std::exp (glibc, < 1 ulp): over [−746, 710] including
// the subnormal and overflow ranges, densely near 0 and at the reduction boundaries, plus
// NaN and ±∞. Normal results must be within 1 ulp (what is measured is printed); subnormal
// ones within 1 unit of the smallest subnormal.
#include <gtest/gtest.h>

#include <cfloat>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "tandem/filter/vexp.hpp"

namespace {

double ulps(double got, double ref) {
  if (got == ref) return 0.0;
  if (std::fabs(ref) < DBL_MIN) return std::fabs(got - ref) / std::numeric_limits<double>::denorm_min();
  const double ulp = std::nextafter(std::fabs(ref), INFINITY) - std::fabs(ref);
  return std::fabs(got - ref) / ulp;
}

}  // namespace

TEST(VectorisedExp, WithinOneUlpOfStdExpOverTheWholeRange) {
  std::vector<double> x;
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> wide(-746.0, 710.0), small(-1.0, 1.0), deep(-745.2, -700.0);
  for (int i = 0; i < 400000; ++i) x.push_back(wide(rng));
  for (int i = 0; i < 100000; ++i) x.push_back(small(rng));
  for (int i = 0; i < 100000; ++i) x.push_back(deep(rng));  // subnormal results
  for (int k = -1075; k <= 1024; ++k)                      // reduction boundaries (k ± ½)ln2
    for (double off : {-0.5, 0.5})
      for (double eps : {-1e-12, 0.0, 1e-12}) x.push_back((k + off) * 0.69314718055994530942 + eps);
  for (double v : {0.0, -0.0, 1e-300, -1e-300, 709.78, 709.782712893384, -708.39641853226408, -745.13321910194110})
    x.push_back(v);
  std::vector<double> y(x.size());
  // Odd length and unaligned start exercise the masked tail.
  tandem::filter::vexp(x.data() + 1, y.data() + 1, static_cast<long>(x.size()) - 1);
  tandem::filter::vexp(x.data(), y.data(), 1);
  double worst_normal = 0.0, worst_sub = 0.0;
  for (size_t i = 0; i < x.size(); ++i) {
    const double ref = std::exp(x[i]);
    const double u = ulps(y[i], ref);
    if (std::fabs(ref) >= DBL_MIN || ref == 0.0)
      worst_normal = std::max(worst_normal, u);
    else
      worst_sub = std::max(worst_sub, u);
    ASSERT_TRUE(std::isfinite(y[i]) || std::isinf(ref)) << "x = " << x[i];
  }
  std::printf("vexp (%s): worst %.2f ulp (normal results), %.2f subnormal units, %zu points\n",
              tandem::filter::simd_isa(), worst_normal, worst_sub, x.size());
  EXPECT_LE(worst_normal, 1.0);
  EXPECT_LE(worst_sub, 1.0);
}

// The table-driven reduction x = (k/16)·ln2 + r (AVX-512) at every table index j = k mod 16
// for negative and positive k, at and beside the boundaries (k ± ½)·ln2/16 where the rounding
// of k changes, densely over the exponents the moment-matching kernels produce ([−40, 0]).
TEST(VectorisedExp, WithinOneUlpAtEveryTableEntryAndReductionBoundary) {
  std::vector<double> x;
  const double l16 = 0.69314718055994530942 / 16.0;
  for (int k = -17216; k <= 16383; ++k)
    for (double off : {-0.5, 0.0, 0.5})
      for (double eps : {-1e-13, 0.0, 1e-13}) x.push_back((k + off) * l16 + eps);
  std::mt19937_64 rng(22);
  std::uniform_real_distribution<double> kernel_range(-40.0, 0.0);
  for (int i = 0; i < 200000; ++i) x.push_back(kernel_range(rng));
  std::vector<double> y(x.size());
  tandem::filter::vexp(x.data(), y.data(), static_cast<long>(x.size()));
  double worst = 0.0;
  for (size_t i = 0; i < x.size(); ++i) worst = std::max(worst, ulps(y[i], std::exp(x[i])));
  std::printf("vexp (%s): worst %.2f ulp at the %zu table/boundary/kernel-range points\n", tandem::filter::simd_isa(),
              worst, x.size());
  EXPECT_LE(worst, 1.0);
}

TEST(VectorisedExp, SpecialValues) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = INFINITY;
  std::vector<double> x = {nan, inf, -inf, 710.0, 1000.0, -746.0, -1e6, 0.0, -0.0, 1.0, -1.0};
  std::vector<double> y(x.size());
  tandem::filter::vexp(x.data(), y.data(), static_cast<long>(x.size()));
  EXPECT_TRUE(std::isnan(y[0]));
  EXPECT_EQ(y[1], inf);
  EXPECT_EQ(y[2], 0.0);
  EXPECT_EQ(y[3], inf);
  EXPECT_EQ(y[4], inf);
  EXPECT_EQ(y[5], 0.0);
  EXPECT_EQ(y[6], 0.0);
  EXPECT_EQ(y[7], 1.0);
  EXPECT_EQ(y[8], 1.0);
  EXPECT_LE(ulps(y[9], std::exp(1.0)), 1.0);
  EXPECT_LE(ulps(y[10], std::exp(-1.0)), 1.0);
}
