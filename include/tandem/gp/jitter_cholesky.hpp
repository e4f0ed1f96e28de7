#pragma once
/// @file
/// Cholesky factorisation of a noisy Gram matrix with the jitter ladder of math-spec §11.1.

#include <Eigen/Cholesky>
#include <Eigen/Core>

namespace tandem::gp {

/// Result of factoring A + εI.
struct JitterCholesky {
  Eigen::LLT<Eigen::MatrixXd> llt;  ///< factor of the matrix actually used (A + jitter·I)
  double jitter = 0.0;              ///< absolute value ε added to the diagonal (0: none needed)
  bool ok = false;                  ///< false when even the largest rung failed

  /// log|A + εI| = 2 Σ log L_ii. Valid only when ok.
  double log_det() const;
};

/// Factors A (symmetric, dim n×n). If the plain factorisation fails, adds ε·mean(diag A) with
/// ε = 1e-10, 1e-9, …, 1e-6 in turn (§11.1) and reports the ε·mean(diag A) that worked.
/// Every later use (β, K̃⁻¹) must come from this same factor. Cost O(n³/3) per rung.
JitterCholesky jitter_cholesky(const Eigen::MatrixXd& A);

}  // namespace tandem::gp
