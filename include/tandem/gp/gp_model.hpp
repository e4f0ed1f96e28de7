#pragma once
/// @file
/// Multi-output GP regression model: E independent output GPs over shared training inputs
/// (math-spec §1–§3), each with its own SE-ARD length-scales, signal and noise variance and a
/// constant prior mean.
///
/// A GpModel is immutable once built. It caches everything prediction and moment matching need:
/// per output a, the Cholesky factor L_a of the noisy Gram K̃_a = K_a + σ_{n,a}² I (+ jitter),
/// the weights β_a = K̃_a⁻¹(y_a − m0_a 1) and the inverse K̃_a⁻¹, all from the same jittered
/// matrix (§11.1).

#include <Eigen/Core>
#include <vector>

namespace tandem::gp {

/// Hyper-parameters of all E outputs, log scale (math-spec §2).
struct GpHyper {
  Eigen::MatrixXd log_ell;  ///< E×D: log length-scales ℓ_{a,d}
  Eigen::VectorXd log_sf;   ///< E: log signal standard deviation α_a
  Eigen::VectorXd log_sn;   ///< E: log noise standard deviation σ_{n,a}
};

class GpModel {
 public:
  /// Builds the model from training inputs X (N×D), targets Y (N×E), hyper-parameters and the
  /// constant prior means m0 (dim E). Throws tandem::Error on inconsistent dimensions,
  /// non-finite values or a Gram matrix that stays indefinite after the jitter ladder.
  /// Cost O(E·N³).
  GpModel(Eigen::MatrixXd X, Eigen::MatrixXd Y, GpHyper hyper, Eigen::VectorXd mean);

  int n() const { return static_cast<int>(X_.rows()); }  ///< training points N
  int d() const { return static_cast<int>(X_.cols()); }  ///< input dimension D
  int e() const { return static_cast<int>(Y_.cols()); }  ///< outputs E

  const Eigen::MatrixXd& inputs() const { return X_; }   ///< N×D
  const Eigen::MatrixXd& targets() const { return Y_; }  ///< N×E
  const GpHyper& hyper() const { return hyper_; }
  const Eigen::VectorXd& mean() const { return mean_; }  ///< m0, dim E
  const Eigen::MatrixXd& beta() const { return beta_; }  ///< N×E, column a = β_a
  /// K̃_a⁻¹ (N×N) of output a.
  const Eigen::MatrixXd& inv_gram(int a) const { return inv_gram_[static_cast<size_t>(a)]; }
  /// Lower Cholesky factor of K̃_a (+ jitter).
  const Eigen::MatrixXd& chol(int a) const { return chol_[static_cast<size_t>(a)]; }
  /// Absolute jitter added to K̃_a's diagonal (0 when none was needed).
  double jitter(int a) const { return jitter_(a); }
  double signal_var(int a) const;  ///< α_a²
  double noise_var(int a) const;   ///< σ_{n,a}²
  /// True when every output has the same length-scales (moment matching can share Q).
  bool shared_length_scales() const { return shared_ell_; }

  /// (G1)–(G2) at a deterministic input x (dim D): posterior mean (dim E) and latent variance
  /// (dim E, without σ_n²). Allocates a k_* temporary; not for the real-time path. O(E·N²).
  void predict(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> mean_out,
               Eigen::Ref<Eigen::VectorXd> var_out) const;

 private:
  Eigen::MatrixXd X_, Y_;
  GpHyper hyper_;
  Eigen::VectorXd mean_;
  Eigen::MatrixXd beta_;
  std::vector<Eigen::MatrixXd> inv_gram_, chol_;
  Eigen::VectorXd jitter_;
  bool shared_ell_ = false;
};

/// Noise-free SE-ARD Gram matrix K(A, B) (rows of A × rows of B) of one output with log
/// length-scales `log_ell` (dim D) and log signal std `log_sf`. O(|A|·|B|·D).
Eigen::MatrixXd se_ard_gram(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                            const Eigen::VectorXd& log_ell, double log_sf);

}  // namespace tandem::gp
