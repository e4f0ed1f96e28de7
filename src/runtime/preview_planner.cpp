// The daemon's look-ahead preview (tandem/runtime/preview_planner.hpp).
#include "tandem/runtime/preview_planner.hpp"

#include <algorithm>
#include <cmath>

#include "tandem/core/error.hpp"

namespace tandem::runtime {

std::string PreviewOptions::validate() const {
  if (points < 0 || points > kMaxPreviewPoints)
    return "preview points must be in [0, " + std::to_string(kMaxPreviewPoints) + "] (got " + std::to_string(points) + ")";
  if (!(rate_hz > 0.0 && rate_hz <= 1000.0)) return "preview rate must be in (0, 1000] Hz";
  return "";
}

PreviewPlanner::PreviewPlanner(const model::Bundle& bundle, const validate::Validator& validator,
                               double loop_period_s, PreviewOptions options)
    : bundle_(bundle), validator_(validator), loop_period_(loop_period_s), opt_(options), vws_(validator),
      history_(validator.dof()) {
  if (const std::string e = opt_.validate(); !e.empty()) throw Error("preview: " + e);
  if (!(loop_period_s > 0.0) || !(bundle.period > 0.0)) throw Error("preview: the loop's and the model's periods must be > 0");
  if (validator.dof() != kYumiJoints) throw Error("preview: the validator must have the YuMi's 14 joints");
  // α₀ < 1 and the last point at α₀ + K T / T_model: ⌈that⌉ ≤ ⌈K T / T_model⌉ + 1 steps.
  max_steps_ = static_cast<int>(std::ceil(opt_.points * loop_period_s / bundle.period - 1e-9)) + 1;
  if (!opt_.on()) return;
  for (const auto& t : bundle.tasks) ws_.push_back(std::make_unique<filter::GpAdfWorkspace>(*t.filter));
  const int D = bundle.layout.dim(), J = bundle.joints();
  m_.resize(D);
  mp_.resize(D);
  P_.resize(D, D);
  Pp_.resize(D, D);
  target_.resize(kYumiJoints);
  step_mean_.resize(J, max_steps_ + 1);
  step_sd_.resize(J, max_steps_ + 1);
  joint_index_ = validator.check_joint_names(bundle.robot_dofs);  // as ControlLoop's driven joints
}

bool PreviewPlanner::tick(double now_s, const ControlLoop& loop, const TargetSample& published, PreviewSample& out) {
  if (!opt_.on()) return false;
  const int J = static_cast<int>(step_mean_.rows());
  if (busy_ && (loop.task() != task_ || !loop.has_belief())) busy_ = false;  // a switch, a new person
  if (!busy_) {
    const Mode mode = loop.mode();
    if (now_s < next_due_ || !loop.has_belief() || (mode != Mode::tracking && mode != Mode::predict_only)) return false;
    if (loop.task() < 0 || loop.task() >= static_cast<int>(ws_.size())) return false;
    next_due_ = now_s + 1.0 / opt_.rate_hz - 0.5 * loop_period_;
    busy_ = true;
    task_ = loop.task();
    m_ = loop.tracker().mean();
    P_ = loop.tracker().cov();
    alpha0_ = std::clamp(loop.last_hold_fraction(), 0.0, 1.0);
    steps_ = std::max(1, static_cast<int>(std::ceil(alpha0_ + opt_.points * loop_period_ / bundle_.period - 1e-9)));
    steps_ = std::min(steps_, max_steps_);
    done_ = 0;
    history_ = loop.history();
    for (int i = 0; i < kYumiJoints; ++i) base_[i] = published.position[i];
    target_seq_ = published.seq;
    mode_ = published.mode;
    step_mean_.col(0) = m_.head(J);
    step_sd_.col(0) = P_.diagonal().head(J).cwiseMax(0.0).cwiseSqrt();
    return false;  // the first prediction at the next tick: this one already made a target
  }
  // One prediction per tick.
  const filter::GpAdfModel& f = *bundle_.tasks[static_cast<std::size_t>(task_)].filter;
  const filter::MomentStatus st = filter::predict(f, *ws_[static_cast<std::size_t>(task_)], m_, P_, mp_, Pp_);
  if (!st.ok() || !mp_.allFinite() || !Pp_.allFinite()) {
    busy_ = false;
    ++failed_;
    return false;
  }
  m_ = mp_;
  P_ = Pp_;
  ++done_;
  step_mean_.col(done_) = m_.head(J);
  step_sd_.col(done_) = P_.diagonal().head(J).cwiseMax(0.0).cwiseSqrt();
  if (done_ < steps_) return false;
  finish(out);
  busy_ = false;
  ++made_;
  return true;
}

void PreviewPlanner::finish(PreviewSample& out) {
  const int J = static_cast<int>(step_mean_.rows()), K = opt_.points;
  const double per_point = loop_period_ / bundle_.period;
  for (int j = 0; j < K; ++j) {
    const double a = alpha0_ + (j + 1) * per_point;
    int s = static_cast<int>(std::floor(a));
    double frac = a - s;
    if (s >= steps_) {  // rounding at the last point
      s = steps_ - 1;
      frac = 1.0;
    }
    for (int i = 0; i < kYumiJoints; ++i) {
      target_(i) = base_[i];
      out.sigma[j][i] = 0.0;  // a joint the model does not drive
    }
    for (int q = 0; q < J; ++q) {
      const int i = joint_index_[static_cast<std::size_t>(q)];
      target_(i) = step_mean_(q, s) + frac * (step_mean_(q, s + 1) - step_mean_(q, s));
      out.sigma[j][i] = step_sd_(q, s) + frac * (step_sd_(q, s + 1) - step_sd_(q, s));
    }
    validate::validate(validator_, vws_, target_, history_, validate::Policy::clamp);
    history_.push(vws_.output);
    for (int i = 0; i < kYumiJoints; ++i) {
      out.position[j][i] = vws_.output(i);
      out.limit_flags[j][i] = static_cast<std::int8_t>(vws_.flags[static_cast<std::size_t>(i)]);
    }
  }
  out.target_seq = target_seq_;
  out.task_id = task_;
  out.mode = mode_;
  out.period_s = loop_period_;
  out.points = K;
}

}  // namespace tandem::runtime
