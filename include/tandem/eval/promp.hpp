#pragma once
/// @file
/// Interaction ProMP (iProMP), the baseline tandem is compared against (math-spec §9, S7:
/// Maeda et al., Auton. Robots 41(3), 2017; conditioning as in Paraschos et al., NIPS 2013).
///
/// Model. One probabilistic movement primitive over the *joint* human + robot trajectory. Each of
/// the P human and Q robot DoFs is y_d(z) = ψ(z)ᵀ w_d + ε_d on the phase z ∈ [0, 1], with B
/// normalised Gaussian basis functions ψ (PrompBasis). The stacked weights
///   w = [w_{H,1} … w_{H,P}, w_{R,1} … w_{R,Q}] ∈ ℝ^{n_w},  n_w = B(P+Q),
/// are Gaussian, w ~ N(μ_w, Σ_w). Each demonstration pair gives one weight vector by a ridge fit
/// on its own phase z = t / duration; μ_w is their mean and Σ_w their sample covariance with a
/// documented shrinkage (PrompOptions::shrinkage): with R demonstrations the sample covariance has
/// rank ≤ R − 1, usually below n_w (pitfall 11.9). ε_d ~ N(0, σ_d²), with σ_d² the pooled mean
/// squared residual of the ridge fits of DoF d.
///
/// Conditioning (I1)–(I3). A human observation y* ∈ ℝ^P at phase z has H = [I_P ⊗ ψ(z)ᵀ, 0] and
/// noise Σ_y* = diag(σ_{H,1}², …) (× PrompOnlineOptions::noise_scale). The weight belief is updated
/// by the Kalman form of (I1)–(I3), one observation at a time; only the P×P innovation matrix is
/// factored, never Σ_w. Sequential updates equal the batch update on all observations (they are
/// conditionally independent given w), which test/eval/test_promp.cpp checks against the dense
/// joint-Gaussian formula.
///
/// Phase (Maeda 2017, "time scaling"). The human's total duration is unknown online. A grid of
/// candidate scalings α_g of the demonstrations' mean duration T̄ gives candidate phases
/// z_g(t) = min(t / (α_g T̄), 1). For every candidate the belief is conditioned on the same
/// observations, and the candidate of largest observation likelihood
///   log p(y*_{1:n} | α_g) = Σ_j log N(y*_j | H_j μ_{j−1}, S_j)
/// (prediction-error decomposition of the sequential update) is chosen; its belief gives the
/// robot's command. With PrompOnlineOptions::known_duration > 0 the phase is known instead.
///
/// Online. At each step the whole robot trajectory ψ(z)ᵀμ⁺_{w,R} is re-planned from the updated
/// weights and the command is its value at the current phase: this is iProMP's nature, and what
/// makes its command jump when an observation arrives or the phase estimate switches.
///
/// Design (STYLE.md §2): Promp is immutable after fit(); PrompOnline holds every buffer, sized
/// once, so observe() and command() need no new memory (written allocation-free with noalias
/// and in-place solves; not yet proved by an allocation-counting test). Cost per observation:
/// G candidates × (P·B·n_w + P²·n_w + n_w²·P) flops, G = grid size (1 with a known phase).

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <string>
#include <vector>

#include "tandem/io/demonstration.hpp"

namespace tandem::eval {

/// B normalised Gaussian basis functions on the phase z ∈ [0, 1]:
///   b_i(z) = exp(−(z − c_i)² / (2 h²)),  ψ_i(z) = b_i(z) / Σ_j b_j(z),
/// centres c_i evenly spaced over [0, 1] (c_0 = 0, c_{B−1} = 1), width h = width × (1/(B−1)).
/// The rows sum to 1 at every z (also outside [0, 1]). B ≥ 2.
class PrompBasis {
 public:
  /// @throws tandem::Error unless B ≥ 2 and width > 0 (finite).
  PrompBasis(int B, double width);
  int size() const { return B_; }
  double width() const { return width_; }  ///< h in units of the centre spacing
  /// ψ(z) into `out` (dim B). Allocation-free. The exponents are shifted by their maximum
  /// before exp(), so far outside [0, 1] the nearest basis takes the weight 1 instead of 0/0.
  void eval(double z, Eigen::Ref<Eigen::VectorXd> out) const;
  /// Basis matrix Φ (n × B), row j = ψ(z_j)ᵀ.
  Eigen::MatrixXd matrix(const Eigen::VectorXd& z) const;

 private:
  int B_;
  double width_, h2_;
};

/// How to fit a Promp. Defaults: see docs/promp-baseline.md.
struct PrompOptions {
  int basis = 15;           ///< B per DoF
  double width = 0.6;       ///< basis width h in units of the centre spacing
  double ridge = 1e-9;      ///< λ of the per-demonstration fit w = (ΦᵀΦ + λI)⁻¹Φᵀy
  /// κ: Σ_w = S + κ · (tr S / n_w) · I, S the unbiased sample covariance of the weights.
  /// Makes Σ_w positive definite when R − 1 < n_w; 1e-4 changes the letters' numbers by < 1 %.
  double shrinkage = 1e-4;
  std::string validate() const;  ///< empty when valid, else the reason
};

/// The learned joint ProMP. Immutable.
class Promp {
 public:
  /// Fits μ_w, Σ_w and the noise variances from R ≥ 2 demonstration pairs. human[i] and robot[i]
  /// must have the same sample times (one recording) and ≥ 2 samples; DoF names must agree
  /// across demonstrations. The phase of sample j of pair i is time(j) / duration_i.
  /// @throws tandem::Error on bad options or inconsistent demonstrations.
  static Promp fit(const std::vector<io::Demonstration>& human, const std::vector<io::Demonstration>& robot,
                   const PrompOptions& options = {});

  /// A ProMP from a given weight distribution (tests, synthetic data). mean dim n_w =
  /// B(P+Q), cov n_w×n_w symmetric PSD, noise_var dim P+Q (> 0), mean_duration > 0.
  /// @throws tandem::Error on wrong sizes or non-finite values.
  Promp(PrompBasis basis, int P, int Q, Eigen::VectorXd weight_mean, Eigen::MatrixXd weight_cov,
        Eigen::VectorXd noise_var, double mean_duration);

  /// Ridge fit of one trajectory: W (B × n_dof), column d = (ΦᵀΦ + λI)⁻¹Φᵀ Y.col(d), with
  /// Φ = basis.matrix(phase). Y is n × n_dof.
  static Eigen::MatrixXd fit_weights(const PrompBasis& basis, const Eigen::VectorXd& phase,
                                     const Eigen::MatrixXd& Y, double ridge);

  const PrompBasis& basis() const { return basis_; }
  int human_dof() const { return P_; }   ///< P
  int robot_dof() const { return Q_; }   ///< Q
  int n_weights() const { return static_cast<int>(mu_.size()); }  ///< n_w = B(P+Q)
  const Eigen::VectorXd& weight_mean() const { return mu_; }      ///< μ_w (dim n_w)
  const Eigen::MatrixXd& weight_cov() const { return Sigma_; }    ///< Σ_w (n_w×n_w)
  /// σ_d² per DoF (dim P+Q, human first): pooled mean squared residual of the ridge fits.
  const Eigen::VectorXd& noise_var() const { return noise_; }
  double mean_duration() const { return T_; }  ///< T̄ [time units of the demonstrations]
  /// Durations of the training demonstrations (empty for the direct constructor).
  const Eigen::VectorXd& durations() const { return durations_; }
  const std::vector<std::string>& human_names() const { return hnames_; }
  const std::vector<std::string>& robot_names() const { return rnames_; }

 private:
  Promp() : basis_(2, 1.0) {}
  PrompBasis basis_;
  int P_ = 0, Q_ = 0;
  Eigen::VectorXd mu_;
  Eigen::MatrixXd Sigma_;
  Eigen::VectorXd noise_;
  double T_ = 0.0;
  Eigen::VectorXd durations_;
  std::vector<std::string> hnames_, rnames_;
};

/// (I1)–(I3) for one human observation y (dim P) at phase z with noise covariance R (P×P, PD):
/// updates mean (n_w) and cov (n_w×n_w) in place and returns log N(y | Hμ, HΣHᵀ + R), the
/// observation's predictive log-density. On a non-PD innovation or non-finite input the belief
/// is left unchanged and NaN is returned. Allocates (convenience form; PrompOnline does not).
double promp_condition(const Promp& model, double z, const Eigen::Ref<const Eigen::VectorXd>& y,
                       const Eigen::Ref<const Eigen::MatrixXd>& R, Eigen::VectorXd& mean,
                       Eigen::MatrixXd& cov);

/// Trajectory of every DoF (human then robot) at phase z under a weight belief: mean (dim P+Q)
/// and variance ψᵀΣ_ddψ (+ σ_d² when with_noise). Allocates.
void promp_trajectory_at(const Promp& model, const Eigen::VectorXd& mean, const Eigen::MatrixXd& cov,
                         double z, bool with_noise, Eigen::VectorXd& out_mean,
                         Eigen::VectorXd& out_var);

/// Options of the online predictor.
struct PrompOnlineOptions {
  /// > 0: the phase is known, z(t) = min(t / known_duration, 1), and no grid is used.
  double known_duration = 0.0;
  int grid = 31;               ///< G candidate scalings, log-spaced in [α_min, α_max]
  /// α_min (duration = α T̄); 0: the shortest training demonstration's T_i / T̄, divided by
  /// scaling_margin (Maeda 2017 takes the candidates from the demonstrations' range).
  double min_scaling = 0.0;
  double max_scaling = 0.0;    ///< α_max; 0: the longest T_i / T̄ times scaling_margin
  double scaling_margin = 1.1; ///< widening of the demonstrations' range (≥ 1)
  double noise_scale = 1.0;    ///< multiplies the human noise variances σ_{H,d}² in Σ_y*
  bool band_with_noise = true; ///< command variance includes σ_{R,d}² (a new demonstration's band)
  std::string validate() const;  ///< empty when valid, else the reason
};

/// The robot command at one step.
struct PrompCommand {
  Eigen::VectorXd mean;  ///< dim Q
  Eigen::VectorXd sd;    ///< dim Q, standard deviation per DoF
  double scaling = 1.0;  ///< α̂ (duration = α̂ T̄); known_duration / T̄ with a known phase
  double phase = 0.0;    ///< z at the commanded time
  int observations = 0;  ///< human observations conditioned on so far
};

/// Online iProMP: condition on the human samples as they arrive, command the robot.
/// Keeps a pointer to the model, which must outlive it.
class PrompOnline {
 public:
  /// @throws tandem::Error on invalid options, or a scaling range of 0 with a model that has
  ///         no training durations (the direct constructor).
  explicit PrompOnline(const Promp& model, const PrompOnlineOptions& options = {});
  /// Back to the prior (no observations).
  void reset();
  /// Conditions every candidate on the human sample y (dim P) at time t ≥ 0 (same time units as
  /// the demonstrations), with noise Σ_y* = noise_scale · diag(σ_H²) + diag(extra_var)
  /// (extra_var: the sample's own sensor variance, dim P, ≥ 0; empty = none). Non-finite input
  /// rejects the sample; a candidate whose innovation is not PD is left unchanged. Both count
  /// a rejection. Returns false if the sample was rejected as a whole.
  /// @throws tandem::Error on a wrong dimension.
  bool observe(double t, const Eigen::Ref<const Eigen::VectorXd>& y,
               const Eigen::Ref<const Eigen::VectorXd>& extra_var = Eigen::VectorXd());
  /// The robot's command at time t from the candidate of largest likelihood (ties: the one
  /// nearest α = 1). Needs no new memory after the first call with the same `out`.
  void command(double t, PrompCommand& out) const;
  /// Log-likelihood of the observations so far per candidate (dim G), and the scalings.
  const Eigen::VectorXd& log_likelihoods() const { return loglik_; }
  const Eigen::VectorXd& scalings() const { return alpha_; }
  int best() const;  ///< index of the chosen candidate
  int rejected() const { return rejected_; }
  const Promp& model() const { return *model_; }

 private:
  double phase_of(int g, double t) const;
  const Promp* model_;
  PrompOnlineOptions opt_;
  Eigen::VectorXd alpha_, loglik_, durations_;
  std::vector<Eigen::VectorXd> mean_;
  std::vector<Eigen::MatrixXd> cov_;
  Eigen::MatrixXd R_;       // Σ_y* of the current sample
  Eigen::VectorXd R_base_;  // noise_scale · σ_H²
  int n_obs_ = 0, rejected_ = 0;
  // scratch
  mutable Eigen::VectorXd psi_, r_, v_;
  Eigen::MatrixXd HS_, A_, S_;
  Eigen::LLT<Eigen::MatrixXd> llt_;
};

}  // namespace tandem::eval
