#pragma once
/// @file
/// The one place where tandem's belief moves over time: a GP-ADF filter object that owns its
/// state (in the spirit of a Kalman filter object that holds x and P), on the Model/Workspace
/// rule. The daemon's control loop (runtime::ControlLoop), `tandem predict`
/// (model::filter_sequence), the evaluation (eval::FilterPredictor, FilterBankPredictor) and the
/// C API's filter handle are thin users of it, so what is evaluated is what the robot runs.
///
/// State. The belief N(m, P) of step k = step(), and whether it is still a *prediction* (no
/// observation of step k was taken: a dropout, or a command looked ahead), plus the prepared
/// one-step prediction N(m̂_{k+1|k}, P̂_{k+1|k}) of the current belief and its validity.
///
/// Operations (each allocation-free after construction; none throws on numerical trouble, and
/// a failing one keeps the belief):
///  - reset(m0, P0, k): the belief N(m0, P0) at step k, taken as observed (no update of step k).
///  - prepare(): the one-step prediction filter::predict(m, P) of the current belief, if not
///    prepared yet. A real-time caller runs it off the pose → target path; every change of the
///    belief voids it.
///  - predict_to(k): predictions up to step k (the steps in between have no observation).
///  - update(π, Σ_π): the observation of the step after the current one (step() + 1): the
///    prepared prediction (made now if needed) updated through h (filter::update). predict then
///    update is filter::step bit for bit, so it is the same step whether or not it was prepared.
///  - observe(k, π, Σ_π): the observation of step k ≥ step(): k = step() updates a belief that
///    is still a prediction (a command looked ahead to it), k > step() predicts to k − 1 and
///    updates; a stale step (k < step(), or k = step() already observed) changes nothing.
///  - command(k, mean, sd): the leading joints' mean and sd at step k (predicted ahead when
///    needed); hold(α, mean): the first-order hold m + α (m̂_{k+1|k} − m) between two steps.
///
/// Innovation gate (InnovationGate; docs/filter.md "Innovation gate"). An observation whose
/// normalised innovation squared under the filter's own predicted observation covariance,
/// (π − m_h)ᵀ (S_h + Σ_π)⁻¹ (π − m_h), exceeds the χ²_F quantile of the gate's false-alarm rate
/// is *gated*: it updates nothing, the tracker predicts through it as through a dropout (the
/// belief becomes the step's prediction) and the result's code is StepCode::gated. Re-acquisition:
/// when no observation has been accepted for more than `reacquire_after` steps, the gate opens
/// and stays open until an observation passes it again, so a person who really is elsewhere is
/// never locked out. While open, an observation outside it is taken with S inflated to put its
/// NIS at the threshold (filter::update's `soften`): the belief moves towards a person who
/// moved step by step, and a glitch that arrives meanwhile moves it the less the farther off it
/// is. The first observation taken outside counts in reacquisitions().
///
/// Jump test (InnovationGate::jump_factor, GpAdfModel::observation_step_limit(); docs/filter.md
/// "Jump test"), before the innovation test: a person moves continuously, a glitch jumps. An
/// observation that is farther from the previous one received, in some channel i, than
/// c · g · L_i + z √(Σ_π,ii + Σ_prev,ii) (c the factor, g the steps between them, L_i the largest
/// step of channel i in the demonstrations, z = √χ²_1(1 − α)) starts a *jump*: it and the ones
/// after it are gated until one jumps back to within that bound of the last accepted
/// observation (the glitch ended), or until the gate opens (re-acquisition: the person really
/// moved). While the gate is open a pose that jumps from the previous one (and not back to the
/// last accepted one) is still gated, once: the next is taken wherever it is. It catches a
/// glitch that lies inside the filter's own uncertainty (a 0.3 m marker swap on a hand whose h
/// is uncertain by ±0.3 m) and a burst of them, and passes a person c times faster than the
/// fastest demonstrated one. Off without a step limit in the model.
///
/// Phase slip (InnovationGate::phase_slip, filter::PhaseSlip; docs/filter.md "Phase slip"): a
/// person faster or slower than the filter's phase leaves the gate *along* the motion, a glitch
/// off it. While the gate is shut, an observation above it that is no jump, follows an accepted
/// observation (the previous one received was taken: a glitch burst's later samples follow a
/// gated one) within kSlipStepFactor · g · L of it, and whose innovation a phase error of at
/// most `phase_slip` explains (what is left, NIS⊥, inside g · nis_scale · χ²_{F−1}(1 − α)) is
/// taken from the prediction widened along the phase by that error's variance; it counts in
/// slips(), not in gated(), and the gate stays armed. Needs a phase and a step limit in the
/// model and F ≥ 2; off with rate modes (their changing mode follows a change of pace).
///
/// Rate modes (GpAdfModel::rate_modes(), docs/filter.md "Rate modes"): with M > 1 modes the
/// tracker is an interacting multiple-model estimator (Blom & Bar-Shalom 1988). It keeps one
/// belief N(m_j, P_j) per mode and the mode probabilities μ_j. prepare() mixes the beliefs for
/// each mode (c_j = Σ_i Π_ij μ_i, weights Π_ij μ_i / c_j), predicts each mixture through f and
/// adds the mode's rate variance; update() updates every mode's prediction through h and sets
/// μ_j ∝ c_j N(π; m_h,j, S_j). A mode's prediction or posterior whose rate mean is negative is
/// projected onto ρ = 0 along its regression on ρ (a pace is never negative). mean() and cov() are the moment-matched mixture Σ_j μ_j N(m_j, P_j)
/// (what the daemon commands and previews from); the gate tests the smallest NIS of the modes
/// (an observation is gated when no mode explains it); StepResult::log_likelihood is the
/// mixture's, log Σ_j c_j N(π; m_h,j, S_j), and workspace() holds the last mode's update. Every
/// mode is updated whatever the observation (also a gated one), so the step's cost does not
/// depend on the data. M = 1 is the single filter bit for bit.
///
/// Cost: update() and observe() M MMs of h (and M of f if not prepared); prepare() and each
/// predicted step M MMs of f. Wrong dimensions throw tandem::Error (before anything changes).

#include <Eigen/Core>
#include <string>
#include <vector>

#include "tandem/filter/gp_adf.hpp"

namespace tandem::filter {

/// The tracker's innovation gate. A glitch (a marker swap, a reflection, a person walking behind
/// the tracked one) lies far outside the predicted innovation; a real observation lies inside it
/// with probability 1 − false_alarm when the filter's moments are right.
struct InnovationGate {
  /// Default false-alarm rate α (docs/filter.md "Innovation gate": the rate measured on clean
  /// held-out data and the smallest glitch it stops).
  static constexpr double kDefaultFalseAlarm = 1e-4;
  /// Default time without an accepted observation after which the gate opens [s]: longer than a
  /// marker swap (bursts of 0.2 s), short enough that a person who really moved is followed
  /// again within 0.5 s.
  static constexpr double kDefaultReacquireS = 0.3;
  /// Default jump factor c (docs/filter.md "Jump test"): a person may step up to c times farther
  /// than the farthest step of the demonstrations (issue 16's speeds go to 3×).
  static constexpr double kDefaultJumpFactor = 5.0;
  /// Default largest phase error the phase-slip test explains (docs/filter.md "Phase slip"): half
  /// the motion (a person at 2× is half a motion ahead at its end).
  static constexpr double kDefaultPhaseSlip = 0.5;

  /// α: P(NIS > threshold) for a χ²_F innovation, in (0, 0.5]; 0 turns the gate off.
  double false_alarm = kDefaultFalseAlarm;
  /// Steps without an accepted observation after which a gated one is taken (re-acquisition);
  /// 0: never (a gated person stays gated). 6 = kDefaultReacquireS at 20 Hz.
  long reacquire_after = 6;
  /// The NIS the filter gives per DoF on data it has not seen, in (0, 1] (model::TaskModel::
  /// nis_scale, from training's calibration folds): the threshold is nis_scale · χ²_F(α), so a
  /// filter whose S is wider than its real innovations still turns a glitch away.
  double nis_scale = 1.0;

  bool on() const { return false_alarm > 0.0; }
  /// "" when the fields are in range, else what is wrong.
  std::string validate() const;
  /// The default gate for a filter stepping every `period_s` seconds: reacquire_after =
  /// ⌈reacquire_s / period_s⌉. @throws tandem::Error on a period ≤ 0 or bad values.
  static InnovationGate for_period(double period_s, double false_alarm = kDefaultFalseAlarm,
                                   double reacquire_s = kDefaultReacquireS, double nis_scale = 1.0,
                                   double jump_factor = kDefaultJumpFactor, double phase_slip = kDefaultPhaseSlip);
  /// for_period's gate for a caller that times re-acquisition on its own clock
  /// (Tracker::open_gate_if_quiet: tandemd's loop, the C API's tracker): reacquire_after = 0.
  static InnovationGate on_caller_clock(double period_s, double false_alarm, double reacquire_s, double nis_scale,
                                        double jump_factor = kDefaultJumpFactor,
                                        double phase_slip = kDefaultPhaseSlip) {
    InnovationGate g = for_period(period_s, false_alarm, reacquire_s, nis_scale, jump_factor, phase_slip);
    g.reacquire_after = 0;
    return g;
  }
  /// c of the jump test, in [0, 1e6]; 0 turns the jump test off (the innovation test stays).
  double jump_factor = kDefaultJumpFactor;
  /// The phase-slip test's largest phase shift |δ| (filter::PhaseSlip::max_shift), in [0, 1]; 0
  /// turns it off. While the gate is shut, an observation above it that is no jump, follows an
  /// accepted one within Tracker::kSlipStepFactor times the step limit, and whose innovation a
  /// phase error of at most this explains (what is left of it, NIS⊥, inside
  /// nis_scale · χ²_{F−1}(1 − α), relaxed over gaps as the threshold is) is taken from the
  /// prediction widened along the phase, not gated: the filter lags or leads a faster or slower
  /// person along the motion, and a glitch is off it. Needs a phase and a step limit in the model
  /// (GpAdfModel::phase_index(), observation_step_limit()), F ≥ 2 and no rate modes.
  double phase_slip = kDefaultPhaseSlip;
  /// No gate: every finite observation is taken (the filter as before the gate).
  static InnovationGate off() { return InnovationGate{0.0, 0, 1.0, 0.0, 0.0}; }
};

class Tracker {
 public:
  /// @param model    the filter's model; must outlive the tracker (not copied).
  /// @param threads  1 or 2 (GpAdfWorkspace: a persistent worker thread shares the moment
  ///                 matching; results identical).
  /// @param gate     the innovation gate (default: on, InnovationGate's defaults).
  /// The belief starts at N(0, I) at step 0; call reset() with the task's initial belief.
  /// @throws tandem::Error on threads ∉ {1, 2} or a bad gate.
  explicit Tracker(const GpAdfModel& model, int threads = 1, const InnovationGate& gate = InnovationGate{});

  /// Sets the gate (and re-arms it). @throws tandem::Error on a bad gate (nothing changes).
  void set_gate(const InnovationGate& gate);
  const InnovationGate& gate() const { return gate_; }
  /// The gate's threshold on the normalised innovation squared for an observation of the step
  /// after an observation: nis_scale · χ²_F(1 − α) (+∞ when off). g steps after the previous
  /// observation (taken or gated) it is g · nis_scale · χ²_F(1 − α): the scale is measured on
  /// one-step predictions, and the filter's S over a gap is the more over-confident the longer
  /// the gap.
  double gate_threshold() const { return gate_.nis_scale * chi2_; }
  /// The threshold an observation of step k would be tested against now (gate_threshold()
  /// relaxed over the gap since the previous observation; +∞ when the gate is off).
  double threshold_for(long k) const;
  /// True while the gate is open after a re-acquisition (until an observation passes it).
  bool gate_open() const { return open_; }
  /// Opens the gate for the next observation (and, if that one is outside it, until one passes):
  /// re-acquisition on the caller's own clock (tandemd: time since the last accepted pose, as its
  /// poses need not come at the model's period), with reacquire_after = 0 for the step count.
  void open_gate() { forced_ = true; }
  /// open_gate() when no observation was accepted for longer than `reacquire_s` seconds on the
  /// caller's clock (`since_accepted_s`; 1 ns tolerance); reacquire_s ≤ 0: never. tandemd's loop
  /// and the C API's tracker both re-acquire through it.
  void open_gate_if_quiet(double since_accepted_s, double reacquire_s) {
    if (reacquire_s > 0.0 && since_accepted_s > reacquire_s + 1e-9) open_gate();
  }
  /// Observations gated, and re-acquisitions (openings of the gate, also one that ends a jump),
  /// since construction.
  long gated() const { return gated_; }
  /// Of gated(), those the jump test gated.
  long jumps() const { return jumps_; }
  /// Observations above the gate taken because the phase-slip test explained them (not in gated()).
  long slips() const { return slips_; }
  /// True when the phase-slip test runs (gate on, phase_slip > 0, a phase and a step limit in the
  /// model, F ≥ 2, no rate modes).
  bool phase_slip_on() const { return slip_.index >= 0; }
  /// True when the jump test runs (gate on, factor > 0, the model has a step limit).
  bool jump_test_on() const;
  long reacquisitions() const { return reacquisitions_; }

  /// The belief N(m0, P0) at step `step`, as observed. Dimensions checked (throws before any
  /// change); values are the caller's responsibility (the C API and file loaders check them).
  void reset(const Eigen::Ref<const Eigen::VectorXd>& m0, const Eigen::Ref<const Eigen::MatrixXd>& P0,
             long step = 0);

  /// The one-step prediction of the current belief (filter::predict), computed once per belief.
  /// Returns its status; unless ok, prediction_mean()/prediction_cov() are not meaningful.
  MomentStatus prepare();
  /// True when the prediction of the current belief is computed (prepare() was called since
  /// the last change of the belief).
  bool prepared() const { return prepared_; }
  const Eigen::VectorXd& prediction_mean() const { return mn_; }
  const Eigen::MatrixXd& prediction_cov() const { return Pn_; }

  /// Predicts up to step k (no-op when k ≤ step()). Each step moves the belief to the
  /// prediction (which is then not yet observed). On a failing prediction the belief stays at
  /// the last step reached and that status is returned.
  MomentStatus predict_to(long k);

  /// The observation π (dim F) with its extra covariance Σ_π (F×F) for step() + 1. On success
  /// the belief is that step's posterior; gated (StepCode::gated), the belief is that step's
  /// prediction; otherwise the belief is kept (at step()) and the result says why
  /// (predict_failed with `predict` set, or the update's code).
  /// @throws tandem::Error on wrong dimensions only.
  StepResult update(const Eigen::Ref<const Eigen::VectorXd>& pi, const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi);

  /// The observation of step k (see the file comment): StepCode::stale_step (nothing changed)
  /// for a step that can no longer be observed (can_observe(k) false); otherwise the step's
  /// result, with the belief at step k on success (gated: its prediction). On a failed prediction on the way, the belief
  /// stays where the predictions reached. @throws tandem::Error on wrong dimensions only.
  StepResult observe(long k, const Eigen::Ref<const Eigen::VectorXd>& pi,
                     const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi);

  /// True when an observation of step k can still be taken (k > step(), or k = step() while the
  /// belief is a prediction).
  bool can_observe(long k) const { return k > step_ || (k == step_ && predicted_); }

  /// predict_to(k), then the first mean.size() state components' mean and sd (√max(P_ii, 0)).
  /// @throws tandem::Error if mean and sd differ in size or exceed D.
  MomentStatus command(long k, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd);

  /// The first-order hold between the current step and the next: the first mean.size()
  /// components of m + α (m̂_{k+1|k} − m) for α ∈ (0, 1] (prepared if needed), m itself for
  /// α ≤ 0 or when the prediction failed. α is clamped to [0, 1]. Returns the α used.
  double hold(double alpha, Eigen::Ref<Eigen::VectorXd> mean);

  /// Look-ahead from the current belief without changing it: filter::lookahead into the caller's
  /// `means` (D×K) and `covs` (D×(K·D)), the belief after 1 … K predictions without observation
  /// (a controller's preview of the next K steps). Uses the tracker's workspace, whose
  /// diagnostics of the last update it overwrites; the prepared prediction is kept.
  /// Allocation-free. @throws tandem::Error on wrong dimensions.
  LookaheadResult preview(Eigen::Ref<Eigen::MatrixXd> means, Eigen::Ref<Eigen::MatrixXd> covs) {
    return lookahead(model_, ws_, m_, P_, means, covs);
  }

  /// The predicted observation mean of the last update (taken or gated): m_h, with rate modes the
  /// mixture Σ_j c_j m_h,j of the modes' (the innovation is π minus it).
  const Eigen::VectorXd& predicted_observation() const { return multi() ? mh_ : ws_.mh; }
  /// The rate modes' probabilities μ_j of the current belief (size M; [1] without modes).
  const Eigen::VectorXd& mode_probabilities() const { return mu_; }
  /// The number of rate modes M (1: the single filter).
  int modes() const { return static_cast<int>(mu_.size()); }

  long step() const { return step_; }
  /// True when the belief at step() is a prediction (no observation of that step taken).
  bool predicted() const { return predicted_; }
  const Eigen::VectorXd& mean() const { return m_; }
  const Eigen::MatrixXd& cov() const { return P_; }
  const GpAdfModel& model() const { return model_; }
  /// The filter's buffers: after a successful update they describe it (gp_adf.hpp: mh, S,
  /// Cxh, sub_updates, …).
  const GpAdfWorkspace& workspace() const { return ws_; }
  /// The filter's worker thread (threads = 2), e.g. to give it a real-time priority; else null.
  WorkerThread* worker() { return ws_.wf.worker; }

 private:
  const GpAdfModel& model_;
  GpAdfWorkspace ws_;
  Eigen::VectorXd m_, mn_;
  Eigen::MatrixXd P_, Pn_;
  long step_ = 0;
  bool predicted_ = false;
  bool prepared_ = false;
  MomentStatus prepared_status_;
  InnovationGate gate_;
  double chi2_;  // χ²_F(1 − α) of the gate (+∞ when off)
  double chi2_perp_ = 0.0;  // χ²_{F−1}(1 − α): the phase-slip test's threshold before scale and gap
  PhaseSlip slip_;  // index −1 when the test is off; threshold set per observation
  long slips_ = 0;
  long last_accepted_ = 0;  // the step of the last observation taken (or of the reset)
  long last_observed_ = 0;  // the step of the last observation taken or gated by the innovation test (not a jump)
  bool open_ = false, forced_ = false;
  long gated_ = 0, reacquisitions_ = 0;
  // Rate modes (M = mu_.size() > 1): per mode the belief, its prepared prediction and an
  // update's output; the mode probabilities of the belief (mu_), of the prediction (cn_) and of
  // an update (mo_mu_); mixing and log-likelihood scratch. Sized at construction (empty, and
  // mu_ = [1], without modes).
  std::vector<Eigen::VectorXd> mj_, mnj_, mo_;
  std::vector<Eigen::MatrixXd> Pj_, Pnj_, Po_;
  Eigen::VectorXd mu_, cn_, mo_mu_, ll_, wmix_, m0_, d_, mh_;
  Eigen::MatrixXd P0_;
  // The jump test: the previous observation received (taken or gated) and the last accepted
  // one, each with its step and variances (diag Σ_π); inside a jump; z; observations gated by it.
  Eigen::VectorXd jump_prev_, jump_prev_var_, jump_acc_, jump_acc_var_;
  long jump_prev_step_ = 0;
  bool jump_has_prev_ = false, jump_has_acc_ = false, in_jump_ = false;
  bool jump_reopened_ = false;  // this observation ends a jump because the gate opened
  bool open_glitch_ = false;    // the previous observation was gated as a jump while the gate was open
  double jump_z_ = 0.0;
  long jumps_ = 0;

  bool multi() const { return mu_.size() > 1; }
  // prepare() with modes: mixing (mixture() of the mode beliefs with the weights wmix_), then
  // each mode's prediction, and their mixture into mn_, Pn_.
  MomentStatus predict_modes();
  // gated_update() with modes: every mode's prediction (the prepared ones, or the beliefs when
  // they are a prediction of step k) updated, the mode probabilities, the mixture into m_, P_.
  // `jump`: gated by the jump test (the modes are still updated: the same work).
  StepResult update_modes(long k, bool from_prepared, bool jump, const Eigen::Ref<const Eigen::VectorXd>& pi,
                          const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi);
  // m, P ← the mixture Σ_j w_j N(m_j, P_j) (moment-matched).
  void mixture(const Eigen::VectorXd& w, const std::vector<Eigen::VectorXd>& ms,
               const std::vector<Eigen::MatrixXd>& Ps, Eigen::VectorXd& m, Eigen::MatrixXd& P);

  // The gate for an observation of step k: (hard, soft) = (threshold, +∞) while shut; while
  // open or when it opens now (+∞, threshold): taken, S inflated above the threshold.
  bool open_for(long k) const;
  // filter::update of the observation of step k from the prediction (m_pred, P_pred) into the
  // belief, through the gate (shut or open), and the gate's bookkeeping.
  StepResult gated_update(long k, const Eigen::VectorXd& m_pred, const Eigen::MatrixXd& P_pred,
                          const Eigen::Ref<const Eigen::VectorXd>& pi, const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi);
  // After filter::update of step k against `threshold`: the gate's bookkeeping (an accepted or
  // a gated observation).
  void gate_after(long k, const StepResult& r, double threshold, bool jump);
  // The jump test of the observation of step k (updates in_jump_): true when it is gated as a jump.
  bool jump_test(long k, const Eigen::Ref<const Eigen::VectorXd>& pi, const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi);
  // True when pi is farther from `ref` (variances ref_var), g steps apart, than the bound with
  // factor c: c · g · L_i + z √(Σ_π,ii + ref_var_i) in some channel i.
  bool jumps_from(const Eigen::Ref<const Eigen::VectorXd>& pi, const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi,
                  const Eigen::VectorXd& ref, const Eigen::VectorXd& ref_var, long g, double factor) const;
  // The phase-slip test may take the observation of step k: the test is on, the previous
  // observation received was accepted (an unbroken chain: a glitch burst's later samples follow
  // a gated one) and this one lies within kSlipStepFactor · g · L of it.
  bool slip_allowed(long k, const Eigen::Ref<const Eigen::VectorXd>& pi,
                    const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi) const;
  // The step factor of the phase-slip chain: the fastest person the evaluation tests (3× the
  // demonstrations' speed) moves at most 3 L per step.
  static constexpr double kSlipStepFactor = 3.0;
  // After the update of step k: the jump test's references and count.
  void jump_after(long k, const StepResult& r, bool jump, const Eigen::Ref<const Eigen::VectorXd>& pi,
                  const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi);
};

}  // namespace tandem::filter
