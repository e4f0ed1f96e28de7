#pragma once
/// @file
/// Student-t distribution with an integer number of degrees of freedom: the two-sided CDF and
/// quantiles, for small-sample prediction intervals.

namespace tandem {

/// P(|T| < t) for T ~ Student-t with nu ≥ 1 degrees of freedom, t ≥ 0 (Abramowitz & Stegun
/// 26.7.3–26.7.4, exact finite series). O(nu).
double student_t_two_sided_cdf(double t, int nu);

/// The quantile q with P(T ≤ q) = p, 0.5 ≤ p < 1, nu ≥ 1 (bisection on the CDF to 1e-12;
/// for nu > 1000, the normal quantile).
double student_t_quantile(double p, int nu);

}  // namespace tandem
