#include "tandem/core/student_t.hpp"

#include <cmath>

#include "tandem/core/error.hpp"

namespace tandem {

double student_t_two_sided_cdf(double t, int nu) {
  require(nu >= 1 && t >= 0.0, "student_t: need nu >= 1 and t >= 0");
  if (std::isinf(t)) return 1.0;
  const double th = std::atan(t / std::sqrt(static_cast<double>(nu)));
  const double c2 = std::cos(th) * std::cos(th), s = std::sin(th);
  if (nu % 2 == 0) {
    double term = 1.0, sum = 1.0;
    for (int k = 2; k <= nu - 2; k += 2) {
      term *= c2 * (k - 1.0) / k;
      sum += term;
    }
    return s * sum;
  }
  if (nu == 1) return 2.0 * th / M_PI;
  double term = 1.0, sum = 1.0;
  for (int k = 3; k <= nu - 2; k += 2) {
    term *= c2 * (k - 1.0) / k;
    sum += term;
  }
  return 2.0 / M_PI * (th + s * std::cos(th) * sum);
}

double student_t_quantile(double p, int nu) {
  require(p >= 0.5 && p < 1.0 && nu >= 1, "student_t_quantile: need 0.5 <= p < 1 and nu >= 1");
  const double target = 2.0 * p - 1.0;  // P(|T| < q)
  // Beyond 1000 degrees of freedom the normal quantile is within 1e-3 relative.
  auto cdf = [nu](double t) {
    return nu > 1000 ? std::erf(t / std::sqrt(2.0)) : student_t_two_sided_cdf(t, nu);
  };
  double lo = 0.0, hi = 1.0;
  while (cdf(hi) < target) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (cdf(mid) < target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace tandem
