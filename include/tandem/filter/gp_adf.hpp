#pragma once
/// @file
/// The GP-ADF filter step with human-observation uncertainty (math-spec §6).
///
/// State model: ξ_k = f(ξ_{k−1}) + ω (dynamics GP f: ℝ^D → ℝ^D) and π_k = h(ξ_k) + ν + e_k
/// (measurement GP h: ℝ^D → ℝ^F), e_k ~ N(0, Σ_π^k). The belief p(ξ_k | π_{1:k}) ≈ N(m_k, P_k)
/// is propagated by exact moment matching (tandem/filter/moment_matching.hpp) of f at the old
/// belief (predict) and of h at the predicted belief (update), with the noise variances of both
/// GPs included (the GP-ADF convention of (MM6)).
///
/// Design (STYLE.md §2): GpAdfModel is immutable (it shares the two GpModels by
/// shared_ptr<const>); GpAdfWorkspace, built from it, owns every buffer. `step()`, `predict()`
/// and `lookahead()` allocate nothing on the heap (test/filter/test_no_alloc.cpp) and never
/// throw on numerical trouble: they return a status and keep the previous belief. `step()` is
/// `predict()` then `update()`, which a caller may also run apart (the prediction before the
/// observation arrives).
///
/// Cost per step (§12): one MM of f (N_f, D, E = D) and one of h (N_h, D, E = F), plus
/// F³/3 + 3DF² + D²F for the Kalman part and D³/3 for the PD check of P_k.

#include <Eigen/Core>
#include <array>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "tandem/filter/moment_matching.hpp"
#include "tandem/filter/worker_thread.hpp"
#include "tandem/gp/gp_model.hpp"

namespace tandem::filter {

/// What the dynamics GP f was trained on (math-spec §7).
enum class Targets {
  delta,     ///< (P2) targets Δ = ξ_k − ξ_{k−1}: f predicts the increment (default; reverts to
             ///< "stay where you are" away from the data)
  absolute,  ///< (P1) targets ξ_k: f predicts the next state itself
  /// Targets ξ_i,k − ξ_i,k−1 − ξ_{i+1},k−1: the state component that follows (i + 1) is the
  /// rate of component i, and ξ_i,k = ξ_i,k−1 + ξ_{i+1},k−1 + g_i(ξ_{k−1}) holds exactly (a phase
  /// advancing by its rate, s_k = s_{k−1} + ρ_{k−1}). The linear part has exact moments, so the
  /// advance extrapolates to rates outside the training data (a GP of ρ would revert to its mean
  /// there). Only in the per-output constructor; output i must not be the last state component.
  advance,
};

/// Progressive (tempered) measurement update (docs/filter.md "Progressive update"). One
/// update with observation noise R = diag(E_x[var_h(x)] + σ_n,h²) + Σ_π (the GP's own
/// uncertainty at the belief, its noise and the observation's extra uncertainty: everything in
/// S but the spread of h's mean) is split into n sub-updates, each with noise n·R (the GP part
/// evaluated at each sub-update's belief), and each re-does the moment
/// matching of h at the belief the previous sub-update left (an iterated, progressive-
/// correction GP-ADF update). For a linear h the n sub-updates give exactly the single update
/// (the product of n likelihoods N(π; Hξ, nR) is N(π; Hξ, R)); for a nonlinear h each
/// sub-update re-linearises at a narrower belief, so a wide belief no longer overshoots.
/// n is chosen per update from the predicted innovation S = S_h + Σ_π against R: the smallest
/// n with S_ii / (n R_ii) ≤ `ratio` for every i, capped at `max_steps`:
///   n = min(max_steps, max(1, ⌈max_i (S_ii / R_ii) / ratio⌉)),
/// so a converged belief (S ≈ R) costs one sub-update, as the plain update. max_steps = 1 (the
/// default) is the plain update bit for bit.
struct ProgressiveUpdate {
  int max_steps = 1;   ///< cap on n (1 … 64); 1: off
  double ratio = 4.0;  ///< largest S_ii / (n R_ii) one sub-update may take (> 0)
  bool on() const { return max_steps > 1; }
  /// "" when the fields are in range, else what is wrong ("max_steps must be in [1, 64]", …).
  std::string validate() const;
};

/// Interacting multiple models over the phase rate (IMM, Blom & Bar-Shalom 1988; docs/filter.md
/// "Rate modes"). A person keeps a steady pace for most of a motion and changes it now and then
/// (hesitates, speeds up towards a hand-over): one random walk of the rate is a compromise
/// between the two. With `count` = M > 1 modes, mode j's prediction adds `extra_var[j]` to the
/// predicted variance of state component `rate_index` (on top of f's own noise there, which is
/// the steadiest mode's walk), and the mode is a Markov chain with per-step transition
/// probabilities `transition[i][j]` = P(mode j at step k | mode i at step k − 1). filter::Tracker
/// keeps one belief per mode, mixes them before each prediction and weighs them by their
/// innovation likelihoods after each update; what it reports (mean(), cov()) is their
/// moment-matched mixture. count = 1 (the default) is the single filter bit for bit.
struct RateModes {
  static constexpr int kMaxModes = 4;
  int count = 1;        ///< M ∈ [1, kMaxModes]; 1: off
  int rate_index = -1;  ///< the state index of the phase rate ρ (when on)
  std::array<double, kMaxModes> extra_var{};  ///< per mode, ≥ 0, added to P_p(ρ, ρ) per step
  std::array<std::array<double, kMaxModes>, kMaxModes> transition{};  ///< rows sum to 1
  std::array<double, kMaxModes> initial{};  ///< mode probabilities at a reset (sum 1)
  /// Informative: each mode's walk X (the rate's sd after one mean motion over ρ̄,
  /// TrainOptions::rate_noise's unit); 0 when not known.
  std::array<double, kMaxModes> walk{};

  bool on() const { return count > 1; }
  /// "" when the fields are in range for a state of dimension D, else what is wrong.
  std::string validate(int state_dim) const;
  /// Two modes: mode 0 adds nothing (f's own walk), mode 1 adds `extra_var_changing`; per step
  /// mode 0 → 1 with probability p_up and 1 → 0 with p_down, both in (0, 1). The initial
  /// probabilities are the chain's stationary ones, (p_down, p_up) / (p_up + p_down).
  static RateModes two(int rate_index, double extra_var_changing, double p_up, double p_down);
};

/// The phase-slip test of the innovation gate (docs/filter.md "Phase slip"; filter::Tracker sets
/// it while its gate is shut). A person faster or slower than the filter's phase gives an
/// innovation outside the gate that lies *along* the phase: r ≈ b δ, b = Cov[π, s] / Var[s] the
/// predicted observation's regression on the phase s (state component `index`) and δ the phase
/// error. A glitch lies off it. With u = L⁻¹b and w = L⁻¹r (S = LLᵀ) the best shift is
/// δ = uᵀw / uᵀu, and what it leaves, NIS⊥ = wᵀw − (uᵀw)² / uᵀu, is χ²_{F−1} when the
/// innovation is a phase error. An observation above the gate with NIS⊥ ≤ `threshold` and
/// |δ| ≤ `max_shift` is not gated but taken (StepResult::phase_slip) from the prediction
/// widened along the phase's regression line through the state by the phase error's
/// maximum-likelihood variance q = max(0, δ² − 1/uᵀu): P_p + q v vᵀ with v = P_{·s}/P_ss, so
/// the joints move with the phase (linearised through h by b). O(F² + D²) whenever it is taken,
/// O(F²) otherwise.
struct PhaseSlip {
  int index = -1;  ///< the phase's state index; −1: off
  double threshold = std::numeric_limits<double>::infinity();  ///< on NIS⊥
  double max_shift = 0.0;  ///< the largest |δ| explained as a phase error (phase units, [0, 1])
  bool on() const { return index >= 0 && max_shift > 0.0; }
};

/// The two GPs of the filter and the target convention of each output of f. Immutable.
class GpAdfModel {
 public:
  /// @param f        dynamics GP, D inputs and E = D outputs.
  /// @param h        measurement GP, D inputs and F outputs.
  /// @param targets  convention f was trained with, for every output.
  /// @throws tandem::Error if a GP is null or the dimensions do not chain (f.e() ≠ f.d(),
  ///         h.d() ≠ f.d()).
  GpAdfModel(std::shared_ptr<const gp::GpModel> f, std::shared_ptr<const gp::GpModel> h,
             Targets targets = Targets::delta);
  /// Mixed conventions: output i of f predicts the increment of state component i (delta) or
  /// its next value (absolute). A state with slow, integrating components (a phase, a constant
  /// latent style) and components given by them (joint positions) uses both.
  /// @throws tandem::Error as above, or if per_output.size() ≠ D.
  GpAdfModel(std::shared_ptr<const gp::GpModel> f, std::shared_ptr<const gp::GpModel> h,
             std::vector<Targets> per_output);
  /// As above; with `advanced_inputs` f is evaluated at the advanced state (see advanced_inputs()).
  /// @throws tandem::Error as above, or if advanced_inputs is set without an advance output.
  GpAdfModel(std::shared_ptr<const gp::GpModel> f, std::shared_ptr<const gp::GpModel> h,
             std::vector<Targets> per_output, bool advanced_inputs);

  const gp::GpModel& f() const { return *f_; }
  const gp::GpModel& h() const { return *h_; }
  /// Convention of output i of f.
  Targets target(int i) const { return targets_[static_cast<size_t>(i)]; }
  const std::vector<Targets>& targets() const { return targets_; }
  /// True when every output uses `t`.
  bool all_targets(Targets t) const;
  /// a_i = 1 for a delta or advance output, 0 for an absolute one:
  /// ξ_k = A ξ_{k−1} + f(ξ_{k−1}), A = diag(a) + Σ_{i advance} e_i e_{i+1}ᵀ.
  const Eigen::VectorXd& carry() const { return carry_; }
  /// True when some output of f uses Targets::advance (A is then not diagonal).
  bool has_advance() const { return has_advance_; }
  /// The state index of the first advance output (a phase, its rate after it), or −1.
  int phase_index() const { return phase_index_; }
  /// f reads the *advanced* state x = B ξ_{k−1}, B = I + Σ_{i advance} e_i e_{i+1}ᵀ (the phase
  /// already moved on by its rate: x_s = s_{k−1} + ρ_{k−1} = s_k), instead of ξ_{k−1}:
  /// ξ_k = A ξ_{k−1} + g(B ξ_{k−1}). Outputs that are functions of the phase (a style state's
  /// joints) then answer for the phase of step k at any rate, where g(s_{k−1}) answers for
  /// s_{k−1} + ρ̄ of the demonstrations (docs/model.md "Joints at the advanced phase"). B is
  /// linear, so the moments stay exact: MM of g at N(B m, B P Bᵀ), m_p = A m + M,
  /// P_p = A P Aᵀ + V + A₀ C + (A₀ C)ᵀ with A₀ = diag(carry) and C = Cov[B ξ, g] (A = A₀ B).
  bool advanced_inputs() const { return advanced_inputs_; }
  int state_dim() const { return f_->d(); }  ///< D
  int obs_dim() const { return h_->e(); }    ///< F

  /// Static outputs of f: β_a ≡ 0 (constant training targets, e.g. the increments of a phase
  /// rate or a style coordinate, which never change). Their moments are known without the
  /// N×N work: M_a = m0_a, C_{·a} = 0, V_ab = 0 (b ≠ a) and V_aa = α_a² + σ_n,a², an upper
  /// bound of the exact value (they differ by α_a² tr(K̃_a⁻¹ Q_aa)/α_a² ≤ α_a², ~1e-12 for the
  /// constant outputs training makes). `f_moments()` is f without them, so a style state pays
  /// moment matching only for the outputs that move. Empty when no output is static.
  const std::vector<int>& static_outputs() const { return static_; }
  /// f's non-static outputs (a GP over the same inputs), or f itself when none is static.
  const gp::GpModel& f_moments() const { return *f_dyn_; }
  /// State index of output i of f_moments().
  const std::vector<int>& moment_outputs() const { return dyn_; }
  /// How update() corrects (default: the plain single update).
  const ProgressiveUpdate& progressive() const { return progressive_; }
  /// Sets the progressive update (before the model is shared; it is immutable afterwards).
  /// @throws tandem::Error if max_steps ∉ [1, 64] or ratio is not finite and > 0.
  void set_progressive(const ProgressiveUpdate& p);
  /// The IMM over rate modes filter::Tracker runs (default: off, one filter).
  const RateModes& rate_modes() const { return rate_modes_; }
  /// Sets the rate modes (before the model is shared; it is immutable afterwards).
  /// @throws tandem::Error if RateModes::validate(state_dim()) fails.
  void set_rate_modes(const RateModes& r);
  /// The largest change of each observation channel between two consecutive steps in the
  /// training demonstrations (F values in the observation's units, > 0), which the tracker's
  /// jump test scales (InnovationGate::jump_factor); empty (the default, and old model files):
  /// no jump test.
  const Eigen::VectorXd& observation_step_limit() const { return observation_step_; }
  /// Sets it (before the model is shared). @throws tandem::Error unless empty or F finite
  /// values > 0.
  void set_observation_step_limit(const Eigen::VectorXd& limit);

 private:
  std::shared_ptr<const gp::GpModel> f_, h_, f_dyn_;
  std::vector<Targets> targets_;
  Eigen::VectorXd carry_;
  bool has_advance_ = false;
  int phase_index_ = -1;
  bool advanced_inputs_ = false;
  std::vector<int> static_, dyn_;
  Eigen::VectorXd static_mean_, static_var_;
  ProgressiveUpdate progressive_;
  RateModes rate_modes_;
  Eigen::VectorXd observation_step_;
  friend struct StaticMoments;
};

/// Buffers of one filter, sized once from a GpAdfModel. Content between calls is scratch,
/// except that after a successful `step()` the intermediate results below describe that step
/// (useful for diagnostics and smoothing):
///  - `mp`, `Pp`: predicted belief N(m_p, P_p) (dim D, D×D; after a phase slip, PhaseSlip, the
///    prediction widened along the phase);
///  - `Mf`, `Vf`, `Cf`: moments of f at the old belief (D, D×D, D×D; with advanced inputs at
///    the advanced belief N(B m, B P Bᵀ), Cf = Cov[B ξ_{k−1}, g]); otherwise Cov[ξ_{k−1}, ξ_k] is
///    P_{k−1} Aᵀ + Cf with A = diag(model.carry()) (+ the advance entries, GpAdfModel::carry)
///    (P_{k−1} + Cf for delta targets, Cf for absolute targets);
///  - `mh`, `S`, `Cxh`: predicted observation mean (F), innovation covariance S = S_h + Σ_π
///    (F×F, including the jitter actually used) and Cov[ξ_k, π_k] (D×F).
///
/// The sizes are the model's, taken at construction (the moment-matching kernels are compiled
/// for each small D all the same: MomentWorkspace).
class GpAdfWorkspace {
 public:
  /// @param threads 1 (default): everything on the calling thread; 2: a persistent worker
  ///                thread, created here, computes about half of the output pairs of each
  ///                moment-matching call (results identical to threads = 1).
  /// @throws tandem::Error if threads ∉ {1, 2}.
  explicit GpAdfWorkspace(const GpAdfModel& model, int threads = 1);
  /// True when this workspace was sized for a model of the same dimensions.
  bool fits(const GpAdfModel& model) const;
  int threads() const { return worker_ ? 2 : 1; }

 private:
  std::unique_ptr<WorkerThread> worker_;  // before wf, wh (they keep a pointer to it)

 public:
  MomentWorkspace wf;  ///< moment-matching workspace of f (its non-static outputs)
  MomentWorkspace wh;  ///< moment-matching workspace of h
  /// Moments of f's non-static outputs before they are scattered into Mf, Vf, Cf (sized only
  /// when f has static outputs).
  Eigen::VectorXd Md;
  Eigen::MatrixXd Vd, Cd;
  Eigen::VectorXd Mf, mp, mk;         ///< D
  Eigen::VectorXd mh, r, wr;          ///< F
  Eigen::MatrixXd Vf, Cf, Pp, Pk, Lp;  ///< D×D
  Eigen::MatrixXd Sh, S, Ls;          ///< F×F
  Eigen::MatrixXd Cxh;                ///< D×F
  Eigen::MatrixXd B;                  ///< F×D
  /// Scratch of the progressive update (update_progressive): the current sub-update belief
  /// and the plain update's innovation (restored into mh, S, Ls, wr, Cxh at the end).
  Eigen::VectorXd mi;
  Eigen::MatrixXd Pi;
  Eigen::VectorXd mh0, wr0;
  Eigen::MatrixXd S0, Ls0;
  Eigen::MatrixXd Cxh0;
  /// Sub-updates the last update() took (1 for the plain update).
  int sub_updates = 1;
  /// Scratch of predict() for models with advance outputs (sized only for them): m_p and A P
  /// before they are written out (m_p, P_p may alias m, P).
  Eigen::VectorXd ma;
  Eigen::MatrixXd AP;
};

/// Outcome of `step()`.
enum class StepCode {
  ok = 0,                  ///< belief updated
  non_finite_observation,  ///< π or Σ_π has NaN/Inf; belief kept
  predict_failed,          ///< moments of f failed (see StepResult::predict); belief kept
  update_failed,           ///< moments of h failed (see StepResult::update); belief kept
  innovation_not_pd,       ///< S = S_h + Σ_π not PD even after the jitter ladder; belief kept
  posterior_not_pd,        ///< P_k = P_p − C S⁻¹ Cᵀ failed its Cholesky check; belief kept
  stale_step,              ///< Tracker::observe: that step can no longer be observed; nothing changed
  /// The normalised innovation squared exceeded the gate (update()'s `gate`, the Tracker's
  /// InnovationGate): the observation is implausible under the filter's own prediction (a
  /// tracker glitch); the update's belief is untouched (the Tracker predicts through it).
  gated,
};

/// Diagnostics of one filter step.
struct StepResult {
  StepCode code = StepCode::ok;
  MomentStatus predict;  ///< status of MM_f at the old belief
  MomentStatus update;   ///< status of MM_h at the predicted belief
  /// log N(π_k | m_h, S), the observation's predictive log-density (gating, task likelihood).
  /// NaN unless code is ok or gated.
  double log_likelihood = std::numeric_limits<double>::quiet_NaN();
  /// The normalised innovation squared (π − m_h)ᵀ S⁻¹ (π − m_h) at the prediction, χ²_F when the
  /// filter's moments are right: what the innovation gate tests. NaN when S was not factored.
  double nis = std::numeric_limits<double>::quiet_NaN();
  /// γ ≥ 1 the update inflated S by (update()'s `soften`: the innovation gate open for a
  /// re-acquisition, NIS above its threshold); 1: the plain update.
  double inflation = 1.0;
  /// Absolute jitter added to S's diagonal (ε·mean diag S, ε ∈ {1e-10, …, 1e-6}); 0 if none.
  double jitter = 0.0;
  /// h (or f) is out of support at the belief (§11.4): the update is then almost void.
  bool out_of_support = false;
  /// Taken above the gate because the innovation lies along the phase (PhaseSlip), from the
  /// prediction widened along the phase; `inflation` > 1 only when the NIS under the widened S
  /// was still above the gate (S then inflated to put it there).
  bool phase_slip = false;
  /// The phase-slip test's best phase shift δ, the NIS it leaves, NIS⊥, and the phase error's
  /// maximum-likelihood variance q = max(0, δ² − 1/bᵀS⁻¹b) a taken slip widens the prediction by
  /// (NaN when not run).
  double slip_shift = std::numeric_limits<double>::quiet_NaN();
  double slip_nis = std::numeric_limits<double>::quiet_NaN();
  double slip_var = std::numeric_limits<double>::quiet_NaN();

  bool ok() const { return code == StepCode::ok; }
};

/// Predict only, (P1) or (P2): moments of f at N(m, P) (with process noise), then
///   delta:    m_p = m + M_Δ,  P_p = P + V_Δ + C_Δ + C_Δᵀ
///   absolute: m_p = M,        P_p = V
///   mixed:    m_p = A m + M,  P_p = A P Aᵀ + V + A C + Cᵀ Aᵀ,  A = diag(model.carry())
///             (+ e_i e_{i+1}ᵀ for each advance output i, exact: the advance is linear)
/// P_p symmetrised. m_p, P_p (dim D, D×D) may alias m, P. On a status other than ok,
/// m_p and P_p are untouched, except MomentCode::non_finite_output (the prediction of a finite
/// but far-off belief overflowed): they then hold it, so a caller that aliases loses its belief
/// (filter::Tracker and filter::step never alias). Allocation-free. Cost: one MM of f.
/// @throws tandem::Error on wrong dimensions.
MomentStatus predict(const GpAdfModel& model, GpAdfWorkspace& ws,
                     const Eigen::Ref<const Eigen::VectorXd>& m,
                     const Eigen::Ref<const Eigen::MatrixXd>& P, Eigen::Ref<Eigen::VectorXd> m_p,
                     Eigen::Ref<Eigen::MatrixXd> P_p);

/// Update only, (U1)–(U5) below, at a predicted belief N(m_pred, P_pred) that `predict()` made
/// from the previous posterior: predict(m, P → m_pred, P_pred) followed by
/// update(m_pred, P_pred, π, Σ_π → m_out, P_out) gives bit for bit what step(m, P, π, Σ_π)
/// gives (step() is these two calls). The prediction depends only on the previous posterior,
/// so a real-time caller computes it before the observation arrives and, when it does, pays only
/// the moments of h and the Kalman part (tandemd: docs/daemon.md, "The split step").
/// m_pred, P_pred are copied into ws.mp, ws.Pp first (skipped when they are those buffers), so
/// m_out, P_out may alias them. The result's `predict` status is left ok (the caller holds
/// predict()'s), `out_of_support` is h's. Unless ok, m_out and P_out are untouched.
/// `gate`: a threshold on the normalised innovation squared (StepResult::nis); above it the
/// result is StepCode::gated before any correction (+∞, the default: no gate). `soften`: above
/// it S is inflated to γS, γ = NIS / soften (StepResult::inflation), so the update takes the
/// observation as one at that threshold: a robust update whose correction shrinks as the
/// innovation grows (the Tracker's open gate; +∞, the default: never). `slip`: the phase-slip
/// test (PhaseSlip; off by default), which takes an observation above `gate` whose innovation
/// lies along the phase from the prediction widened along it (then ws.Pp and ws.Cxh hold the
/// widened prediction's).
/// @throws tandem::Error on wrong dimensions or a slip index outside the state. Allocation-free.
StepResult update(const GpAdfModel& model, GpAdfWorkspace& ws,
                  const Eigen::Ref<const Eigen::VectorXd>& m_pred,
                  const Eigen::Ref<const Eigen::MatrixXd>& P_pred, const Eigen::Ref<const Eigen::VectorXd>& pi,
                  const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi, Eigen::Ref<Eigen::VectorXd> m_out,
                  Eigen::Ref<Eigen::MatrixXd> P_out, double gate = std::numeric_limits<double>::infinity(),
                  double soften = std::numeric_limits<double>::infinity(), const PhaseSlip& slip = PhaseSlip{});

/// The progressive update (ProgressiveUpdate) with the options `opt` instead of the model's:
/// n sub-updates (n by opt's rule, ws.sub_updates), sub-update i at the belief N(m_i, P_i)
/// (m_0, P_0 = the prediction): (m_h, S_h, C_xh) = MM_h(m_i, P_i), S = S_h + (n − 1)·diag(E[var_h]
/// + σ_n,h²) + n·Σ_π, then (U3)–(U5). With n = 1 it is update() bit for bit. The result's
/// log_likelihood and ws.mh, ws.S, ws.Ls, ws.wr, ws.Cxh are those of the plain update's
/// predicted innovation (at the prediction, S = S_h + Σ_π), so gating and NIS mean the same;
/// ws.mp, ws.Pp stay the prediction. Any sub-update failing keeps m_out, P_out untouched.
/// update() calls this with model.progressive() when that is on. Allocation-free.
/// @throws tandem::Error on wrong dimensions or bad options.
StepResult update_progressive(const GpAdfModel& model, GpAdfWorkspace& ws,
                              const Eigen::Ref<const Eigen::VectorXd>& m_pred,
                              const Eigen::Ref<const Eigen::MatrixXd>& P_pred,
                              const Eigen::Ref<const Eigen::VectorXd>& pi,
                              const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi, Eigen::Ref<Eigen::VectorXd> m_out,
                              Eigen::Ref<Eigen::MatrixXd> P_out, const ProgressiveUpdate& opt);

/// One GP-ADF step: predict as above, then (U1)–(U5) (`update()`):
///   (U1) (m_h, S_h, C_xh) = MM_h(m_p, P_p), S_h with measurement noise
///   (U2) S = S_h + Σ_π   (Σ_π symmetrised; jitter ladder if S is not PD)
///   (U3)–(U4) m_k = m_p + C_xh S⁻¹ (π − m_h)
///   (U5) P_k = P_p − BᵀB, B = L⁻¹C_xhᵀ, L = chol(S); symmetrised, checked PD.
/// @param m         in/out belief mean, dim D (m_{k−1} in, m_k out).
/// @param P         in/out belief covariance, D×D.
/// @param pi        observation π_k, dim F.
/// @param Sigma_pi  its extra uncertainty Σ_π^k, F×F PSD (zero allowed).
/// @return diagnostics; unless ok, m and P are unchanged (no throw, no abort).
/// @throws tandem::Error on wrong dimensions only. Allocation-free.
StepResult step(const GpAdfModel& model, GpAdfWorkspace& ws, Eigen::Ref<Eigen::VectorXd> m,
                Eigen::Ref<Eigen::MatrixXd> P, const Eigen::Ref<const Eigen::VectorXd>& pi,
                const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi);

/// Result of `lookahead()`.
struct LookaheadResult {
  int steps = 0;        ///< number of predictions written (k when ok)
  MomentStatus status;  ///< status of the first failing prediction, or of the last one
  bool ok() const { return status.ok(); }
};

/// Predicts k = means.cols() steps ahead from N(m, P) without updates.
/// Column j of `means` (D×k) and the D×D block at columns [jD, (j+1)D) of `covs` (D×(k·D))
/// receive the belief after j+1 predictions. Stops at the first failing prediction; columns
/// from there on are untouched. Allocation-free. Cost: k MMs of f.
/// @throws tandem::Error on wrong dimensions.
LookaheadResult lookahead(const GpAdfModel& model, GpAdfWorkspace& ws,
                          const Eigen::Ref<const Eigen::VectorXd>& m,
                          const Eigen::Ref<const Eigen::MatrixXd>& P, Eigen::Ref<Eigen::MatrixXd> means,
                          Eigen::Ref<Eigen::MatrixXd> covs);

}  // namespace tandem::filter
