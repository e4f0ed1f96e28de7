#pragma once
/// @file
/// The squared-exponential ARD kernel (math-spec (K1)) and, for a scalar input, its derivative
/// blocks (D1)–(D4) used by GP movement primitives.
///
/// Hyper-parameters are stored on a log scale: log ℓ (length-scale, a standard deviation, per
/// input dimension), log α (signal standard deviation). The observation noise is never part of
/// the kernel: it is added once, on the diagonal of the Gram matrix.

#include <Eigen/Core>
#include <cmath>

namespace tandem::gp {

/// (K1) k(x, x') = α² exp(−½ (x − x')ᵀ Λ⁻¹ (x − x')), Λ = diag(ℓ²).
/// `inv_ell2` holds 1/ℓ_d² (dim D); `sf2` is α². Cost O(D).
template <typename A, typename B, typename C>
inline double se_ard(const Eigen::MatrixBase<A>& x, const Eigen::MatrixBase<B>& xp,
                     const Eigen::MatrixBase<C>& inv_ell2, double sf2) {
  return sf2 * std::exp(-0.5 * ((x - xp).array().square() * inv_ell2.array()).sum());
}

/// Scalar-input SE kernel and its derivatives with respect to its arguments, r = t − t'.
/// The four blocks of the joint (f, f') prior (math-spec §4):
///   (D1) k_ff = k,   (D2) k_fd = Cov[f(t), f'(t')] = +k r/ℓ²,
///   (D3) k_df = Cov[f'(t), f(t')] = −k r/ℓ²,   (D4) k_dd = k (1/ℓ² − r²/ℓ⁴).
struct ScalarSeKernel {
  double ell;  ///< length-scale ℓ (> 0)
  double sf2;  ///< signal variance α² (> 0)

  double ff(double t, double tp) const {
    const double r = t - tp;
    return sf2 * std::exp(-0.5 * r * r / (ell * ell));
  }
  double fd(double t, double tp) const { return ff(t, tp) * (t - tp) / (ell * ell); }
  double df(double t, double tp) const { return -ff(t, tp) * (t - tp) / (ell * ell); }
  double dd(double t, double tp) const {
    const double r = t - tp, l2 = ell * ell;
    return ff(t, tp) * (1.0 / l2 - r * r / (l2 * l2));
  }
};

}  // namespace tandem::gp
