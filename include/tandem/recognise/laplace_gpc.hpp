#pragma once
/// @file
/// Binary Gaussian-process classification with the Laplace approximation (math-spec §8).
///
/// Latent φ ~ GP(0, K) over inputs x ∈ ℝ^{F_c} with the SE-ARD kernel (K1); labels l_i ∈ {−1, +1};
/// likelihood p(l_i | φ_i) = σ(l_i φ_i), σ the logistic function. The posterior over the training
/// latents is approximated by a Gaussian at its mode φ̂, found by Newton's method in the
/// numerically safe form through B = I + W^½ K W^½ (C3), never forming K⁻¹ or W⁻¹ (§11.8).
///
/// The Gram matrix carries a fixed relative jitter: K = k(X, X) + kGpcJitter·α²·I (§8 "a tiny
/// jitter"); it keeps K positive definite for duplicated training inputs and scales with α², so
/// ∂K/∂log α = 2K holds exactly.
///
/// Design (STYLE.md §2): LaplaceGpc is immutable; prediction into a caller-owned
/// GpcWorkspace allocates nothing.

#include <Eigen/Core>
#include <limits>

namespace tandem::recognise {

/// Relative jitter on the diagonal of the classifier's Gram matrix (K += kGpcJitter·α²·I).
inline constexpr double kGpcJitter = 1e-8;

/// Hyper-parameters of one binary classifier, log scale: SE-ARD length-scales ℓ_d (dim F_c) and
/// signal standard deviation α of the latent. (No noise: the likelihood is the logistic.)
struct GpcHyper {
  Eigen::VectorXd log_ell;  ///< dim F_c
  double log_sf = 0.0;      ///< log α
};

/// Options of the Newton iteration (C3).
struct NewtonOptions {
  int max_iterations = 100;  ///< Newton steps
  int max_halvings = 40;     ///< step halvings per Newton step when Ψ would decrease
  /// Stop when a Newton step changes φ by at most tolerance·(1 + max|φ|) (max norm). Newton
  /// converges quadratically, so the mode is then exact to rounding; a test on Ψ alone (sklearn
  /// stops at ΔΨ < 1e-10) leaves φ wrong by up to ~1e-5 in flat directions.
  double tolerance = 1e-9;
};

/// The Laplace posterior at the mode (C3)–(C5). All vectors dim N, matrices N×N.
struct LaplaceMode {
  Eigen::VectorXd phi;     ///< φ̂, the posterior mode of the training latents
  Eigen::VectorXd a;       ///< a with φ̂ = K a (at convergence a = ∇log p(l|φ̂), (C4))
  Eigen::VectorXd grad;    ///< ∇log p(l|φ̂) = t − σ(φ̂)  (C2)
  Eigen::VectorXd w_sqrt;  ///< W^½ = sqrt(σ(φ̂)(1 − σ(φ̂)))  (C2)
  Eigen::MatrixXd chol_b;  ///< lower L with L Lᵀ = B = I + W^½ K W^½
  double psi = 0.0;            ///< Ψ(φ̂) without the log|K| and 2π terms: −½aᵀφ̂ + log p(l|φ̂)
  double log_evidence = 0.0;   ///< (C5) log q(l | X) = Ψ − Σ log L_ii
  int iterations = 0;          ///< Newton steps taken
  int halvings = 0;            ///< step halvings taken, all steps
  bool converged = false;      ///< met the tolerance within max_iterations
};

/// log p(l | φ) = −Σ log(1 + e^{−l_i φ_i}), computed without overflow. O(N).
double log_likelihood(const Eigen::VectorXd& labels, const Eigen::VectorXd& phi);

/// (C3) Newton/IRLS for the mode of the Laplace posterior given the Gram matrix K (N×N, with
/// jitter) and labels (dim N, each −1 or +1): b = Wφ + ∇log p, a = b − W^½ Lᵀ\(L\(W^½ K b)),
/// φ = K a, from φ = 0; when Ψ would decrease (beyond rounding), the step (in a and φ
/// together) is halved.
/// Throws tandem::Error on bad sizes or labels. Cost O(N³/3) per Newton step.
LaplaceMode laplace_mode(const Eigen::MatrixXd& K, const Eigen::VectorXd& labels,
                         const NewtonOptions& options = {});

/// Noise-free SE-ARD Gram of the classifier K(A, B) (no jitter). O(|A|·|B|·F_c).
Eigen::MatrixXd gpc_gram(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const GpcHyper& h);

/// (C5) log q(l | X, θ) at hyper-parameters θ = [log ℓ (F_c), log α], and, when `grad` is not
/// null, its analytic gradient with respect to θ (dim F_c + 1). The gradient has the explicit
/// term (φ̂ held fixed) and the implicit term through the mode's dependence on θ
/// (dφ̂/dθ = (I + KW)⁻¹ (∂K/∂θ) ∇log p) entering −½ log|B| through W, with
/// ∂log q/∂φ̂_i = −½ [(K⁻¹ + W)⁻¹]_ii ∂W_ii/∂φ_i and ∂W_ii/∂φ_i = W_ii (1 − 2σ(φ̂_i)).
/// Returns −∞ when the mode could not be found. Cost O(N³ + F_c·N²).
double laplace_log_evidence(const Eigen::MatrixXd& X, const Eigen::VectorXd& labels,
                            const GpcHyper& hyper, Eigen::VectorXd* grad,
                            const NewtonOptions& options = {});

/// How the logistic–Gaussian integral η = ∫σ(z) N(z | μ, V) dz (C7) is evaluated.
enum class ProbabilityApprox {
  mackay,  ///< σ(μ / sqrt(1 + πV/8)); |error| ≤ kMackayErrorBound (default)
  probit,  ///< Φ(μ / sqrt(8/π + V)); |error| ≤ kProbitErrorBound
};

/// Bounds on |η_approx − η| over μ ∈ [−6, 6], V ∈ [0, 100], checked in the tests against
/// adaptive quadrature (test/recognise/test_laplace_gpc.cpp prints the measured maxima).
inline constexpr double kMackayErrorBound = 0.0132;  // measured max 0.01310 (μ = ±6, V ≈ 10.3)
inline constexpr double kProbitErrorBound = 0.018;   // measured max 0.01762 (|μ| ≈ 2.2, V → 0)

/// (C7) the class probability P(l = +1) for a latent N(μ, V), V ≥ 0 (clamped). O(1).
double logistic_gaussian(double mu, double var, ProbabilityApprox approx = ProbabilityApprox::mackay);

/// Caller-owned buffers for LaplaceGpc::predict (sized once: N training points).
struct GpcWorkspace {
  explicit GpcWorkspace(int n = 0) : kstar(n), v(n) {}
  Eigen::VectorXd kstar, v;
};

/// A trained binary classifier: training inputs, labels, hyper-parameters and the Laplace
/// posterior at the mode. Immutable.
class LaplaceGpc {
 public:
  /// Builds the classifier and finds its mode (C3). Throws tandem::Error on inconsistent sizes,
  /// non-finite values, labels other than ±1, out-of-range log hyper-parameters (|·| ≥ 50) or a
  /// Newton iteration that did not converge.
  LaplaceGpc(Eigen::MatrixXd X, Eigen::VectorXd labels, GpcHyper hyper,
             const NewtonOptions& options = {});

  int n() const { return static_cast<int>(X_.rows()); }     ///< training points N
  int dim() const { return static_cast<int>(X_.cols()); }   ///< input dimension F_c
  const Eigen::MatrixXd& inputs() const { return X_; }      ///< N×F_c
  const Eigen::VectorXd& labels() const { return labels_; } ///< dim N, ±1
  const GpcHyper& hyper() const { return hyper_; }
  const LaplaceMode& mode() const { return mode_; }
  double signal_var() const { return sf2_; }  ///< α² = k(x, x)

  /// (C6) predictive latent at x (dim F_c): μ_* = k_*ᵀ(t − σ(φ̂)), V_* = k_** − vᵀv with
  /// v = L\(W^½ k_*), clamped at 0. Allocation-free with a workspace of size n(). O(N·F_c + N²).
  void predict_latent(const Eigen::Ref<const Eigen::VectorXd>& x, GpcWorkspace& ws, double& mu,
                      double& var) const;

  /// (C6)+(C7): P(l = +1 | x). Allocation-free. Returns NaN for a non-finite x.
  double probability(const Eigen::Ref<const Eigen::VectorXd>& x, GpcWorkspace& ws,
                     ProbabilityApprox approx = ProbabilityApprox::mackay) const;

 private:
  Eigen::MatrixXd X_;
  Eigen::VectorXd labels_;
  GpcHyper hyper_;
  LaplaceMode mode_;
  Eigen::VectorXd inv_ell2_;
  double sf2_ = 1.0;
};

/// Options of hyper-parameter training by maximising the Laplace evidence (C5).
struct GpcTrainOptions {
  int restarts = 2;              ///< starting points (length-scales × 1, × 3 the input spread)
  int max_iterations = 100;      ///< L-BFGS iterations per start
  double ell_ratio_max = 100.0;  ///< curb: ℓ within [1/r, r] × the spread of its feature group
  double sf_min = 0.1;           ///< curb: α within [sf_min, sf_max]
  double sf_max = 100.0;
  int curb_power = 30;           ///< exponent of the smooth curbs (even)
};

/// What training found.
struct GpcTrainReport {
  double log_evidence = 0.0;  ///< (C5) at the optimum, without the curbs
  int iterations = 0;         ///< L-BFGS iterations, all starts
  int evaluations = 0;        ///< evidence evaluations
};

/// Trains a classifier on (X, labels) by maximising (C5) + curbs over log hyper-parameters with
/// L-BFGS (gp::minimize_lbfgs). `groups` (dim F_c, values 0..G−1, may be empty = one group per
/// feature) ties length-scales: features of one group share one ℓ. Throws tandem::Error on bad
/// data (N < 2, one class only, non-finite values, bad groups or options).
LaplaceGpc train_gpc(const Eigen::MatrixXd& X, const Eigen::VectorXd& labels,
                     const Eigen::VectorXi& groups = Eigen::VectorXi(),
                     const GpcTrainOptions& options = {}, GpcTrainReport* report = nullptr);

}  // namespace tandem::recognise
