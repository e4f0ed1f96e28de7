#pragma once
/// @file
/// Multi-output GP regression model: E independent output GPs over shared training inputs
/// (math-spec §1–§3), each with its own SE-ARD length-scales, signal and noise variance and a
/// constant prior mean.
///
/// A GpModel is immutable once built. It caches everything prediction and moment matching need:
/// per output a, over its n support points Z (the rows of inputs()), weights β_a and a symmetric
/// matrix R_a such that
///   m_a(x) = m0_a + k_a(x, Z) β_a,   var_a(x) = α_a² − k_a(x, Z) R_a k_a(Z, x).
/// Moment matching (filter/moment_matching.hpp) needs nothing else, so both posteriors below
/// share it unchanged.
///
/// - **Exact** (the constructor): Z = X, R_a = K̃_a⁻¹ with K̃_a = K_a + σ_{n,a}² I (+ jitter),
///   β_a = K̃_a⁻¹(y_a − m0_a 1), L_a the Cholesky factor of K̃_a, all from the same jittered
///   matrix (§11.1).
/// - **FITC** (fitc(): the fully independent training conditional, Snelson & Ghahramani 2006,
///   "Sparse Gaussian processes using pseudo-inputs"; the form PILCO's sparse GP uses): M
///   inducing inputs Z, conditioned on all N data (X, Y). With K_mm = K(Z, Z) + δ I (δ the
///   ridge below, more from the jitter ladder), Q_nn = K_nm K_mm⁻¹ K_mn,
///   Λ = diag(K_nn − Q_nn) + σ_n² I and A = K_mm + K_mn Λ⁻¹ K_nm:
///     β_a = A⁻¹ K_mn Λ⁻¹ (y_a − m0_a 1),   R_a = K_mm⁻¹ − A⁻¹,
///   computed as L_m⁻ᵀ B⁻¹ V Λ⁻¹ r and L_m⁻ᵀ (I − B⁻¹) L_m⁻¹ with V = L_m⁻¹ K_mn and
///   B = I + V Λ⁻¹ Vᵀ (B ⪰ I, so the only ill-conditioned factor is K_mm's); L_a = L_m.
///   The step then costs what an exact model of M points costs, while the posterior uses every
///   datum. With Z = X it is the exact posterior up to δ.

#include <Eigen/Core>
#include <vector>

namespace tandem::gp {

/// Hyper-parameters of all E outputs, log scale (math-spec §2).
struct GpHyper {
  Eigen::MatrixXd log_ell;  ///< E×D: log length-scales ℓ_{a,d}
  Eigen::VectorXd log_sf;   ///< E: log signal standard deviation α_a
  Eigen::VectorXd log_sn;   ///< E: log noise standard deviation σ_{n,a}
};

/// How a GpModel's posterior was formed (see the file comment).
enum class GpPosterior { exact, fitc };

/// Ridge δ = kFitcRidge · α_a² added to K_mm's diagonal in the FITC posterior: the noise-free
/// Gram of well-spread inducing inputs is near-singular once ℓ exceeds their spacing. 10⁻⁶ is
/// the ridge PILCO's sparse GP uses; it bounds R_a's entries as snr_max = 1000 bounds K̃⁻¹'s.
inline constexpr double kFitcRidge = 1e-6;

class GpModel {
 public:
  /// Builds the model from training inputs X (N×D), targets Y (N×E), hyper-parameters and the
  /// constant prior means m0 (dim E). Throws tandem::Error on inconsistent dimensions,
  /// non-finite values or a Gram matrix that stays indefinite after the jitter ladder.
  /// Cost O(E·N³).
  GpModel(Eigen::MatrixXd X, Eigen::MatrixXd Y, GpHyper hyper, Eigen::VectorXd mean);

  /// The FITC posterior with inducing inputs Z (M×D, 1 ≤ M ≤ N) conditioned on the data X (N×D),
  /// Y (N×E). Throws tandem::Error as the constructor does, and when K_mm cannot be factored.
  /// Cost O(E·(M²N + M³)).
  static GpModel fitc(Eigen::MatrixXd Z, Eigen::MatrixXd X, Eigen::MatrixXd Y, GpHyper hyper,
                      Eigen::VectorXd mean);

  /// The same kind of posterior on the same data with other hyper-parameters.
  GpModel with_hyper(GpHyper hyper) const;
  /// The GP of outputs `which` (indices into 0..e()−1, in that order): the same kind of
  /// posterior, data and hyper-parameters, and those outputs' β, R, L and jitter copied (not rebuilt).
  GpModel outputs(const std::vector<int>& which) const;

  int n() const { return static_cast<int>(X_.rows()); }  ///< support points (N exact, M FITC)
  int d() const { return static_cast<int>(X_.cols()); }  ///< input dimension D
  int e() const { return static_cast<int>(Y_.cols()); }  ///< outputs E
  /// Data the posterior is conditioned on (= n() for the exact posterior).
  int n_data() const { return static_cast<int>(Y_.rows()); }
  GpPosterior posterior() const { return posterior_; }
  bool sparse() const { return posterior_ != GpPosterior::exact; }

  const Eigen::MatrixXd& inputs() const { return X_; }   ///< n×D support points (X or Z)
  /// n_data×D: the data's inputs (the same matrix as inputs() for the exact posterior).
  const Eigen::MatrixXd& data_inputs() const { return sparse() ? data_X_ : X_; }
  const Eigen::MatrixXd& targets() const { return Y_; }  ///< n_data×E: the data's targets
  const GpHyper& hyper() const { return hyper_; }
  const Eigen::VectorXd& mean() const { return mean_; }  ///< m0, dim E
  const Eigen::MatrixXd& beta() const { return beta_; }  ///< n×E, column a = β_a
  /// R_a (n×n) of output a: K̃_a⁻¹ (exact) or K_mm⁻¹ − A⁻¹ (FITC).
  const Eigen::MatrixXd& inv_gram(int a) const { return inv_gram_[static_cast<size_t>(a)]; }
  /// Lower Cholesky factor of K̃_a (+ jitter), or of K_mm + δ I (+ jitter) for FITC.
  const Eigen::MatrixXd& chol(int a) const { return chol_[static_cast<size_t>(a)]; }
  /// Absolute jitter added to K̃_a's (FITC: K_mm's, δ included) diagonal (0 when none).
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
  GpModel() = default;
  void check_inputs() const;  // dimensions, finiteness and ranges of the stored data
  void size_caches();  // β, jitter, R and L for the support points, and shared_ell_
  void build_exact();
  void build_fitc();

  GpPosterior posterior_ = GpPosterior::exact;
  Eigen::MatrixXd X_, Y_, data_X_;  // support inputs, data targets, data inputs (FITC only)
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
