#pragma once
/// @file
/// tandem's GP-ADF filter behind the OnlinePredictor interface of the online comparison protocol
/// (online_harness.hpp), so that it runs on the same episodes as the iProMP baseline. The belief
/// is moved by filter::Tracker, the daemon's own (tandem/filter/tracker.hpp): this class maps
/// times to steps and counts.
///
/// Time. The filter steps at the model's period Δt (TaskModel trained with stride × sampling
/// period); a human sample or command at time t belongs to step j = round(t / Δt). The belief
/// is a chain over steps:
///  - reset(): the task's initial belief N(m_0, P_0) at step 0 (as model::filter_sequence: the
///    sample of step 0 does not update it; m_0 is already the training's belief at step 0);
///  - observe(t, π, var) for a step j > 0: predict (filter::predict) through the unobserved
///    steps up to j − 1, then one filter::step() with π and Σ_π = diag(var) — predict to j and
///    update. If a command had already predicted the chain to j, only filter::update is left
///    (predict then update is filter::step bit for bit), so it is the same step. At most one update per step: a sample for
///    a step already updated, or for an earlier step, is skipped (observe returns false).
///  - command(t): the belief at step j = round(t / Δt), predicted ahead from the last belief
///    if needed (the predictions are kept: the chain only moves forward); mean and sd of the
///    first Q state components (the robot's joints).
/// With one sample per step this is exactly model::filter_sequence (test/eval/
/// test_filter_predictor.cpp checks bit equality). The phase is not given: the filter
/// estimates it (phase and phase rate are state components), and reset() ignores the
/// duration.
///
/// A failed filter step keeps the belief (at j − 1) and is counted; a non-finite sample or
/// variance is rejected without changing anything. Wrong dimensions throw tandem::Error.
/// observe() and command() allocate nothing after construction (buffers sized once, pointer
/// swaps; test/eval/test_no_alloc_filter_predictor.cpp counts it).

#include <Eigen/Core>
#include <memory>
#include <string>

#include "tandem/eval/online_harness.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/filter/tracker.hpp"
#include "tandem/model/bundle.hpp"

namespace tandem::eval {

class FilterPredictor : public OnlinePredictor {
 public:
  /// @param task    a trained task (its filter model and initial belief); shared, immutable.
  /// @param period  the filter step Δt in the episodes' time unit (> 0).
  /// @param joints  Q: the leading state components commanded (1 ≤ Q ≤ D).
  /// @param unit_s  seconds per time unit (the letters' evaluation counts in samples of 0.01 s):
  ///                the innovation gate's re-acquisition time is in seconds.
  /// @throws tandem::Error on a task without filter, a bad period, Q or unit.
  FilterPredictor(model::TaskModel task, double period, int joints, double unit_s = 1.0);
  std::string name() const override {
    if (!label_.empty()) return label_;
    return limit_ > 0 ? "tandem GP-ADF + step limit (option)" : "tandem GP-ADF (phase estimated)";
  }
  /// A name for the tables instead of the default (e.g. a model trained with other options).
  void set_name(std::string name) { label_ = std::move(name); }
  /// Option (off by default): a command step limiter, a robot feature beside the filter. The
  /// command may move by at most `per_step` × (ρ_k / ρ̄) × (steps since the last command) in
  /// the Euclidean norm of the Q joints, ρ_k the belief's phase rate (state component
  /// `rate_index`) and ρ̄ = `mean_rate`; `per_step` is meant to be the training demonstrations'
  /// largest step at the mean rate (evaluation.cpp). The band (sd) stays the belief's.
  /// per_step ≤ 0 turns it off. @throws tandem::Error on a bad index or rate.
  void set_step_limit(double per_step, int rate_index, double mean_rate);
  /// Runs the filter with this progressive update (filter::ProgressiveUpdate) instead of the
  /// task model's own setting (a copy of the filter model with the option; the GPs are shared).
  /// @throws tandem::Error on bad options.
  void set_progressive(const filter::ProgressiveUpdate& p);
  /// The tracker's innovation gate (default: the task's, model::TaskModel::gate at the period in
  /// seconds, as tandemd runs it). A gated sample is not taken (observe() returns false) and counted in
  /// gated(). @throws tandem::Error on a bad gate.
  void set_gate(const filter::InnovationGate& g) {
    tracker_->set_gate(g);
    gate_ = g;
  }
  /// set_gate(the task's gate at the period in seconds with this false-alarm rate and phase-slip
  /// shift, the other settings tandemd's defaults). @throws tandem::Error on bad values.
  void set_gate_settings(double false_alarm, double phase_slip);
  long gated() const { return tracker_->gated(); }
  /// Sub-updates the filter took since reset (equals updates() for the plain update).
  long sub_updates() const { return sub_updates_; }
  /// Sum of the successful updates' log N(π | m_h, S) since reset (the observations' log
  /// evidence under this model, as the filter approximates it).
  double log_evidence() const { return log_evidence_; }
  void reset(double duration) override;
  bool observe(double t, const Eigen::Ref<const Eigen::VectorXd>& human,
               const Eigen::Ref<const Eigen::VectorXd>& sensor_var) override;
  void command(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd) override;

  /// The step a time maps to: round(t / Δt) (t < 0 maps to 0).
  long step_of(double t) const;
  long belief_step() const { return tracker_->step(); }          ///< step of the current belief
  bool belief_updated() const { return !tracker_->predicted(); } ///< the current belief had an update
  int updates() const { return updates_; }       ///< successful filter steps since reset
  int failed_steps() const { return failed_; }   ///< filter steps that failed since reset
  int skipped() const { return skipped_; }       ///< samples skipped (stale step) since reset
  const Eigen::VectorXd& belief_mean() const { return tracker_->mean(); }
  const Eigen::MatrixXd& belief_cov() const { return tracker_->cov(); }
  const filter::Tracker& tracker() const { return *tracker_; }
  const model::TaskModel& task() const { return task_; }

 private:
  model::TaskModel task_;
  double period_;
  double unit_s_;
  int Q_;
  filter::InnovationGate gate_;  // the tracker's (kept when set_progressive rebuilds it)
  std::unique_ptr<filter::Tracker> tracker_;  // on *task_.filter (rebuilt when that changes)
  Eigen::VectorXd pi_;
  Eigen::MatrixXd Sigma_;
  int updates_ = 0, failed_ = 0, skipped_ = 0;
  long sub_updates_ = 0;
  double log_evidence_ = 0.0;
  std::string label_;
  double limit_ = 0.0, mean_rate_ = 1.0;
  int rate_index_ = -1;
  Eigen::VectorXd last_cmd_, base_cmd_;
  long last_cmd_step_ = -1, base_step_ = -1;
};

}  // namespace tandem::eval
