#pragma once
/// @file
/// Type-II maximum likelihood for multi-output SE-ARD GP regression (math-spec (G3), §7).
///
/// Each output is trained independently (or, with shared_length_scales, all outputs jointly with
/// one ℓ): its negative log marginal likelihood (G3) is minimised
/// over [log ℓ_1..log ℓ_D, log α, log σ_n] by L-BFGS from several starts, with the curbs of
/// §7 / §11.1 added as smooth penalties (the PILCO `hypCurb` form):
///   ((log ℓ_d − log std(X_d)) / log(ell_ratio_max))^p + ((log α − log σ_n) / log(snr_max))^p,
/// which are negligible inside the allowed region and grow steeply outside it.

#include <Eigen/Core>
#include <vector>

#include "tandem/gp/gp_model.hpp"

namespace tandem::gp {

struct GpTrainOptions {
  int restarts = 3;              ///< starting points per output (the first is trainf.m's)
  int max_iterations = 200;      ///< L-BFGS iterations per start
  double snr_max = 1000.0;       ///< curb on α/σ_n (§11.1)
  double ell_ratio_max = 100.0;  ///< curb on ℓ_d / std(X_d) (and its inverse)
  int curb_power = 30;           ///< exponent p of the curb penalty (even)
  bool constant_mean = true;     ///< m0 = mean(y_a); false: m0 = 0
  /// Inputs every output ignores (indices into the columns of X): their length-scale is fixed at
  /// `ignored_ell_ratio` × max(std(X_d), max|X_d|, 1) (the SE kernel is then flat along them to ~1e-8), left out
  /// of the optimisation and of the curb. Lets a model's structure say which state
  /// components a GP may depend on (docs/model.md "Style state") while keeping one input layout
  /// for the filter's moment matching.
  std::vector<int> ignored_inputs;
  double ignored_ell_ratio = 1e4;
  /// Lower bounds on the length-scales, per input (empty, or one value per column of X; 0 = no
  /// bound), enforced by a quadratic barrier ((log ℓ_min − log ℓ_d) / 0.05)² below the bound.
  /// A floor well above an input's spread keeps the GP smooth, almost linear, along it: a
  /// latent style coordinate seen at one value per demonstration then generalises between and
  /// beyond the demonstrations instead of being interpolated like a lookup table.
  std::vector<double> ell_floor;
  /// One length-scale vector for all outputs (each keeps its own α and σ_n), found by minimising
  /// the sum of the outputs' (G3) jointly: (MM4') then has Λ_a = Λ_b for every pair, and the
  /// moment matching builds one exponent matrix for all of them instead of one per pair
  /// (filter/moment_matching.hpp, "shared geometry"). Default: each output its own.
  bool shared_length_scales = false;
};

struct GpTrainReport {
  std::vector<double> nlml;         ///< per output: (G3) at the optimum, without the curb
  std::vector<int> iterations;      ///< per output: L-BFGS iterations over all starts
  std::vector<int> evaluations;     ///< per output: objective evaluations
  std::vector<int> converged_starts;
};

/// (G3) for a given noisy Gram matrix K̃ (N×N) and centred targets y: returns
/// ½ yᵀK̃⁻¹y + ½ log|K̃| + (N/2) log 2π (K̃ factored with the §11.1 jitter ladder), and, when
/// W is not null, W = ββᵀ − K̃⁻¹ with β = K̃⁻¹y, so that ∂(G3)/∂θ = −½ Σ_ij W_ij ∂K̃_ij/∂θ.
/// Returns +∞ when K̃ cannot be factored. O(N³).
double gram_nlml(const Eigen::MatrixXd& Kt, const Eigen::VectorXd& y, Eigen::MatrixXd* W);

/// (G3) −log p(y | X) of one output with centred targets `y` (dim N) and, when `grad` is not
/// null, its gradient with respect to [log ℓ (D), log α, log σ_n] (dim D+2), analytic
/// (S4 eq. 5.9). Returns +∞ when the Gram matrix cannot be factored. O(N³ + D·N²).
double se_ard_nlml(const Eigen::MatrixXd& X, const Eigen::VectorXd& y,
                   const Eigen::VectorXd& log_ell, double log_sf, double log_sn,
                   Eigen::VectorXd* grad);

/// Trains every output's hyper-parameters on (X, Y) and returns the built model. Throws
/// tandem::Error on bad data (non-finite, N < 2, mismatched sizes) or when no start gave a
/// finite likelihood.
GpModel train_gp(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y,
                 const GpTrainOptions& options = {}, GpTrainReport* report = nullptr);

}  // namespace tandem::gp
