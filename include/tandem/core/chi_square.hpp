#pragma once
/// @file
/// The χ² distribution with an integer number of degrees of freedom: the survival function and
/// its inverse, for the tracker's innovation gate (a normalised innovation squared of an
/// F-dimensional Gaussian observation is χ²_F).

namespace tandem {

/// P(X > x) for X ~ χ²_k, k ≥ 1, x ≥ 0 (Abramowitz & Stegun 26.4.4–26.4.5: the exact finite
/// series, e^{−x/2} Σ (x/2)^i / i! for even k; erfc(√(x/2)) plus a series in √x times the normal
/// density for odd k). Accurate in the far tail (no 1 − P cancellation). O(k).
double chi_square_survival(double x, int k);

/// The x with P(X > x) = alpha for X ~ χ²_k: the (1 − alpha) quantile, 0 < alpha < 1, k ≥ 1
/// (bisection on the survival function to a relative 1e-13). @throws tandem::Error otherwise.
double chi_square_quantile_upper(double alpha, int k);

}  // namespace tandem
