#pragma once
/// @file
/// Gaussian-process movement primitives (math-spec §4): per degree of freedom, a GP over the
/// normalised phase s = t / duration ∈ [0, 1] with position *and* velocity observations in one
/// Gram matrix (D5), separate position and velocity noises, hyper-parameters by maximum
/// marginal likelihood over many demonstrations of uneven length.
///
/// Units. Inside a GpmpDof, velocities are per unit phase (velocity [unit/s] × duration [s],
/// §4 "Units"); MovementPrimitive converts them back to per second on retrieval.
///
/// Many demonstrations, exactly. Each demonstration is resampled (linear interpolation in
/// phase) onto a common grid of G phases. The R values at one grid phase are R observations of
/// the same latent value with i.i.d. noise, so they collapse into their mean with noise σ²/R;
/// the marginal likelihood of all R·G observations is the collapsed one plus a closed-form term
/// in the within-phase scatter (see gpmp_nlml()). Training therefore costs O((2G)³) per
/// evaluation, whatever the number of demonstrations, and is exact for the resampled data.
///
/// The band of a new demonstration. A new demonstration at phase s is predicted as
/// f(s) + ε with Var = latent variance + σ_y². σ_y² is estimated from only R demonstrations
/// whose deviations from the mean are smooth in phase (each demonstration is about one
/// independent draw of its deviation), and its maximum-likelihood value is biased low by
/// (R−1)/R. The band is therefore the small-sample prediction interval
///   mean ± t_{R−1, 1−(1−level)/2} · sqrt(latent + σ_y² · R/(R−1)),
/// which tends to the Gaussian band as R grows (R = 1: the Gaussian band).

#include <Eigen/Core>
#include <string>
#include <vector>

#include "tandem/io/demonstration.hpp"

namespace tandem::learn {

/// Hyper-parameters of one DoF, log scale, phase units: (ℓ, σ_0, σ_y, σ_d) of §4.
struct GpmpHyper {
  double log_ell = 0.0;     ///< length-scale over phase
  double log_sf = 0.0;      ///< signal std σ_0
  double log_sn_pos = 0.0;  ///< position noise std σ_y
  double log_sn_vel = 0.0;  ///< velocity noise std σ_d (per unit phase)
};

/// Observations of one DoF. Each has a multiplicity w ≥ 1: its noise variance is σ²/w.
struct GpmpObservations {
  Eigen::VectorXd pos_phase, pos_value, pos_weight;
  Eigen::VectorXd vel_phase, vel_value, vel_weight;
  int size() const { return static_cast<int>(pos_phase.size() + vel_phase.size()); }
};

/// Within-phase scatter of collapsed observations (for the exact likelihood term).
struct GpmpScatter {
  double extra_pos = 0.0;     ///< Σ_g (R_g − 1) over position groups
  double log_w_pos = 0.0;     ///< Σ_g log R_g
  double ss_pos = 0.0;        ///< Σ_g Σ_r (y_gr − ȳ_g)²
  double extra_vel = 0.0, log_w_vel = 0.0, ss_vel = 0.0;  ///< the same for velocities
};

/// Latent prediction at one phase (D6)–(D8): variances without the observation noise.
struct PhasePrediction {
  double pos = 0.0, pos_var = 0.0;  ///< position mean and variance
  double vel = 0.0, vel_var = 0.0;  ///< velocity (per unit phase) mean and variance
  double pos_vel_cov = 0.0;         ///< Cov[f(s), f'(s)]
};

/// (D5) joint Gram matrix of `obs` (positions first, then velocities); with_noise adds
/// σ_y²/w and σ_d²/w on the diagonal. O(n²).
Eigen::MatrixXd gpmp_gram(const GpmpHyper& h, const GpmpObservations& obs, bool with_noise);

/// −log p(observations) under the GPMP prior with constant mean m0 (velocity mean 0), plus the
/// within-phase scatter term of collapsed observations:
///   Σ_groups [ (R−1)/2 log 2πσ² + ½ log R + SS/(2σ²) ]  (positions with σ_y, velocities σ_d).
/// With `grad` (dim 4: log ℓ, log σ_0, log σ_y, log σ_d), its analytic gradient. +∞ when the
/// Gram cannot be factored. O(n³).
double gpmp_nlml(const GpmpHyper& h, double m0, const GpmpObservations& obs,
                 const GpmpScatter& scatter, Eigen::Vector4d* grad);

/// The posterior GP of one DoF given observations. Immutable.
class GpmpDof {
 public:
  /// Throws tandem::Error if the observations are inconsistent or the Gram is not PD.
  GpmpDof(const GpmpHyper& hyper, double m0, GpmpObservations obs);
  /// (D6)–(D8) at phase s. O(n²).
  PhasePrediction predict(double s) const;
  const GpmpHyper& hyper() const { return hyper_; }
  double prior_mean() const { return m0_; }
  double pos_noise_var() const;  ///< σ_y²
  double vel_noise_var() const;  ///< σ_d² (per unit phase)²
  const GpmpObservations& observations() const { return obs_; }
  double jitter() const { return jitter_; }

 private:
  GpmpHyper hyper_;
  double m0_;
  GpmpObservations obs_;
  Eigen::VectorXd alpha_;  // K̃⁻¹ (y − m)
  Eigen::MatrixXd L_;      // chol(K̃)
  double jitter_ = 0.0;
};

struct GpmpOptions {
  int grid = 0;               ///< common phase grid G for training; 0: median length, ≤ 200
  bool use_velocity = true;   ///< include velocity observations
  int restarts = 3;           ///< L-BFGS starts per DoF
  int max_iterations = 200;   ///< per start
  double snr_max = 1000.0;    ///< curb on σ_0/σ_y (and σ_0/(ℓσ_d))
  int max_condition_points = 400;  ///< per observation type in condition_on()
  std::string validate() const;    ///< empty when valid
};

struct GpmpReport {
  int grid = 0;                  ///< G used
  std::vector<double> nlml;      ///< per DoF, at the optimum (without curbs)
  std::vector<int> evaluations;  ///< per DoF
};

/// Retrieval of a primitive on a grid of K phases (for plots and the later pipeline stages).
struct Retrieval {
  Eigen::VectorXd phase;      ///< K phases, 0 … 1
  Eigen::VectorXd time;       ///< phase × duration [s]
  Eigen::MatrixXd pos, pos_var;   ///< K × n_dof, latent variance
  Eigen::MatrixXd vel, vel_var;   ///< K × n_dof, per second
  Eigen::MatrixXd pos_vel_cov;    ///< K × n_dof, [unit²/s]
  Eigen::VectorXd pos_noise_var;  ///< n_dof: σ_y² (maximum likelihood)
  Eigen::MatrixXd band95;         ///< K × n_dof: half-width of a new demonstration's 95 % band
};

/// All DoFs of one agent.
class MovementPrimitive {
 public:
  /// Learns hyper-parameters per DoF and conditions on all demonstrations. Demonstrations must
  /// share DoF names. Throws tandem::Error on bad input.
  static MovementPrimitive fit(const std::vector<io::Demonstration>& demos, const GpmpOptions& options = {},
                               GpmpReport* report = nullptr);
  /// The same hyper-parameters, conditioned on one demonstration only (smoothing and retrieval
  /// of that demonstration; at most options.max_condition_points per type, evenly spaced).
  MovementPrimitive condition_on(const io::Demonstration& demo) const;

  int n_dof() const { return static_cast<int>(dofs_.size()); }
  const std::vector<std::string>& dofs() const { return names_; }
  const GpmpDof& dof(int i) const { return dofs_[static_cast<size_t>(i)]; }
  double duration() const { return duration_; }  ///< [s]: mean of the demonstrations'
  int demonstrations() const { return n_demos_; }  ///< R, the number conditioned on
  /// Half-width of the band that holds a new demonstration's position at phase s with
  /// probability `level` (see the file comment). O(n²).
  double band_half_width(int dof, double s, double level = 0.95) const;
  /// Batch retrieval onto K ≥ 2 evenly spaced phases. O(K·n_dof·n²).
  Retrieval retrieve(int K) const;

 private:
  MovementPrimitive() = default;
  std::vector<std::string> names_;
  std::vector<GpmpDof> dofs_;
  double duration_ = 0.0;
  int n_demos_ = 0;
  GpmpOptions options_;
};

}  // namespace tandem::learn
