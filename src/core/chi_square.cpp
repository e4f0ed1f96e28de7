#include "tandem/core/chi_square.hpp"

#include <cmath>
#include <string>

#include "tandem/core/error.hpp"

namespace tandem {

double chi_square_survival(double x, int k) {
  if (k < 1) throw Error("chi-square: the degrees of freedom must be >= 1, not " + std::to_string(k));
  if (!(x > 0.0)) return 1.0;
  if (std::isinf(x)) return 0.0;
  const double e = std::exp(-0.5 * x);
  if (k % 2 == 0) {  // e^{−x/2} Σ_{i<k/2} (x/2)^i / i!
    double term = 1.0, sum = 1.0;
    for (int i = 1; i < k / 2; ++i) sum += term *= 0.5 * x / i;
    return e * sum;
  }
  // erfc(√(x/2)) + 2φ(√x) Σ_{r=1}^{(k−1)/2} x^{(2r−1)/2} / (1·3·…·(2r−1)), φ the normal density
  const double c = std::sqrt(x);
  constexpr double kInvSqrt2Pi = 0.39894228040143267794;
  double term = c, sum = 0.0;
  for (int r = 1; r <= (k - 1) / 2; ++r) {
    sum += term;
    term *= x / (2 * r + 1);
  }
  return std::erfc(c / std::sqrt(2.0)) + 2.0 * kInvSqrt2Pi * e * sum;
}

double chi_square_quantile_upper(double alpha, int k) {
  if (!(alpha > 0.0 && alpha < 1.0))
    throw Error("chi-square: the tail probability must be in (0, 1), not " + std::to_string(alpha));
  if (k < 1) throw Error("chi-square: the degrees of freedom must be >= 1, not " + std::to_string(k));
  double lo = 0.0, hi = 2.0 * k + 10.0;
  while (chi_square_survival(hi, k) > alpha) lo = hi, hi *= 2.0;
  for (int it = 0; it < 200 && hi - lo > 1e-13 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (chi_square_survival(mid, k) > alpha ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

}  // namespace tandem
