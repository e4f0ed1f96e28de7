#include "tandem/eval/filter_predictor.hpp"

#include <cmath>

#include "tandem/core/error.hpp"

namespace tandem::eval {

FilterPredictor::FilterPredictor(model::TaskModel task, double period, int joints, double unit_s)
    : task_(std::move(task)), period_(period), unit_s_(unit_s), Q_(joints) {
  require(std::isfinite(unit_s) && unit_s > 0.0, "filter predictor: the time unit must be positive");
  require(task_.filter != nullptr, "filter predictor: the task has no filter model");
  require(std::isfinite(period_) && period_ > 0.0, "filter predictor: the period must be positive");
  const int D = task_.filter->state_dim(), F = task_.filter->obs_dim();
  require(Q_ >= 1 && Q_ <= D, "filter predictor: joints must be in [1, state dimension]");
  require(task_.initial_mean.size() == D && task_.initial_cov.rows() == D && task_.initial_cov.cols() == D,
          "filter predictor: the initial belief does not match the state dimension");
  gate_ = task_.gate(period_ * unit_s);
  tracker_ = std::make_unique<filter::Tracker>(*task_.filter, 1, gate_);
  pi_.resize(F);
  Sigma_ = Eigen::MatrixXd::Zero(F, F);
  last_cmd_.resize(Q_);
  base_cmd_.resize(Q_);
  reset(0.0);
}

void FilterPredictor::reset(double /*duration: not used, the filter estimates the phase*/) {
  tracker_->reset(task_.initial_mean, task_.initial_cov, 0);
  updates_ = failed_ = skipped_ = 0;
  sub_updates_ = 0;
  log_evidence_ = 0.0;
  last_cmd_step_ = base_step_ = -1;
}

void FilterPredictor::set_gate_settings(double false_alarm, double phase_slip) {
  set_gate(task_.gate(period_ * unit_s_, false_alarm, filter::InnovationGate::kDefaultReacquireS,
                      filter::InnovationGate::kDefaultJumpFactor, phase_slip));
}

void FilterPredictor::set_step_limit(double per_step, int rate_index, double mean_rate) {
  require(std::isfinite(per_step), "filter predictor: the step limit must be finite");
  if (per_step > 0)
    require(rate_index >= 0 && rate_index < task_.filter->state_dim() && std::isfinite(mean_rate) && mean_rate > 0,
            "filter predictor: the step limit needs the phase rate's index and a positive mean rate");
  limit_ = per_step > 0 ? per_step : 0.0;
  rate_index_ = rate_index;
  mean_rate_ = mean_rate;
}

void FilterPredictor::set_progressive(const filter::ProgressiveUpdate& p) {
  auto copy = std::make_shared<filter::GpAdfModel>(*task_.filter);
  copy->set_progressive(p);
  task_.filter = std::move(copy);
  tracker_ = std::make_unique<filter::Tracker>(*task_.filter, 1, gate_);
  reset(0.0);
}

long FilterPredictor::step_of(double t) const {
  return t <= 0.0 ? 0L : std::lround(t / period_);
}

bool FilterPredictor::observe(double t, const Eigen::Ref<const Eigen::VectorXd>& human,
                              const Eigen::Ref<const Eigen::VectorXd>& sensor_var) {
  if (human.size() != pi_.size() || sensor_var.size() != pi_.size())  // message built only on failure
    throw Error("filter predictor: the sample and its variance must have " + std::to_string(pi_.size()) +
                " entries");
  if (!std::isfinite(t) || !human.allFinite() || !sensor_var.allFinite() || (sensor_var.array() < 0.0).any())
    return false;
  const long j = step_of(t);
  if (!tracker_->can_observe(j)) {  // a step already updated, or an earlier one
    ++skipped_;
    return false;
  }
  pi_ = human;
  Sigma_.diagonal() = sensor_var;
  // A command predicted the chain to j already: only the update is left. Else predict to j − 1
  // and step (the tracker: filter::step bit for bit either way).
  const filter::StepResult r = tracker_->observe(j, pi_, Sigma_);
  if (r.code == filter::StepCode::gated) return false;  // predicted through (Tracker::gated() counts it)
  if (!r.ok()) {
    ++failed_;
    return false;
  }
  ++updates_;
  sub_updates_ += tracker_->workspace().sub_updates;
  log_evidence_ += r.log_likelihood;
  return true;
}

void FilterPredictor::command(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd) {
  if (mean.size() != Q_ || sd.size() != Q_)
    throw Error("filter predictor: command buffers must have " + std::to_string(Q_) + " entries");
  const long j = step_of(t);
  if (!tracker_->command(j, mean, sd).ok()) ++failed_;  // the belief held where predictions reached
  if (limit_ > 0) {
    // Limited against the command of the last earlier step (a second command for the same
    // step, e.g. after its update, is limited against the same base).
    if (j > last_cmd_step_) {
      base_cmd_ = last_cmd_;
      base_step_ = last_cmd_step_;
    }
    if (base_step_ >= 0 && j > base_step_) {
      const double lim = limit_ * std::max(0.0, tracker_->mean()(rate_index_) / mean_rate_) * double(j - base_step_);
      const double d = (mean - base_cmd_).norm();
      if (d > lim) mean = base_cmd_ + (mean - base_cmd_) * (lim / d);
    }
    last_cmd_ = mean;
    last_cmd_step_ = j;
  }
}

}  // namespace tandem::eval
