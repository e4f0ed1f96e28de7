#include "tandem/runtime/control_loop.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "tandem/core/error.hpp"

namespace tandem::runtime {
namespace {

// At most this many filter steps in one cycle (per-pose clock with a burst of poses): the rest
// of the burst is superseded by its newest pose, so a flood cannot stall the loop.
constexpr int kMaxStepsPerCycle = 4;

int find_task(const model::Bundle& b, int task) {
  if (task < 0 || task >= static_cast<int>(b.tasks.size()))
    throw Error("control loop: task index " + std::to_string(task) + " does not exist (the model has " +
                std::to_string(b.tasks.size()) + " tasks)");
  if (!b.tasks[static_cast<std::size_t>(task)].filter)
    throw Error("control loop: task '" + b.tasks[static_cast<std::size_t>(task)].label + "' has no filter model");
  return task;
}

}  // namespace

ControlLoop::ControlLoop(const model::Bundle& bundle, int task, const validate::Validator& validator,
                         ControlLoopOptions options)
    : bundle_(bundle),
      model_(bundle.tasks[static_cast<std::size_t>(find_task(bundle, task))]),
      validator_(validator),
      opt_(options),
      task_(task),
      tracker_(*model_.filter, options.filter_threads),
      smoother_(0, 0.0),
      vws_(validator),
      history_(validator.dof()),
      tracking_(options.tracking) {
  if (validator.dof() != kYumiJoints)
    throw Error("control loop: the URDF must describe the 14 YuMi arm joints (validator has " +
                std::to_string(validator.dof()) + ")");
  if (bundle.obs_dim() != 3)
    throw Error("control loop: the model observes " + std::to_string(bundle.obs_dim()) +
                " human coordinates; tandemd's pose message carries a 3-D position");
  if (!(std::isfinite(opt_.loop_period_s) && opt_.loop_period_s > 0.0) ||
      std::abs(opt_.loop_period_s - validator.period()) > 1e-12)
    throw Error("control loop: the loop period must be > 0 and equal the validator's period");
  if (!(bundle.period > 0.0)) throw Error("control loop: the model's period must be > 0");
  if (!(opt_.correction_decay >= 0.0 && opt_.correction_decay < 1.0))
    throw Error("control loop: the correction decay must be in [0, 1)");
  joint_index_ = validator.check_joint_names(bundle.robot_dofs);  // throws on unknown names
  const int Q = static_cast<int>(joint_index_.size());
  smoother_ = filter::CorrectionSmoother(Q, opt_.correction_decay);
  // The task's gate; re-acquisition is timed by the loop (filter_step), not in model steps.
  tracker_.set_gate(filter::InnovationGate::on_caller_clock(bundle.period, opt_.gate_false_alarm,
                                                           opt_.gate_reacquire_s, model_.nis_scale,
                                                           opt_.gate_jump_factor, opt_.gate_phase_slip));
  tracker_.reset(model_.initial_mean, model_.initial_cov);
  joints_.resize(Q);
  joints_sd_.resize(Q);
  before_.resize(Q);
  pi_.resize(3);
  Spi_.resize(3, 3);
  target_ = validator.rest();
  history_.reset_at_rest(validator.rest());
}

void ControlLoop::reset() {
  tracking_.reset();
  has_belief_ = false;
  started_now_ = false;
  has_held_ = false;
  emits_since_step_ = 0;
  model_clock_s_ = 0.0;
  tracker_.reset(model_.initial_mean, model_.initial_cov);  // voids the old belief's prediction
  smoother_.reset();
}

void ControlLoop::prepare() {
  // N(m̂_{k+1|k}, P̂_{k+1|k}): the model's own expectation of the next state (predict through f
  // only), the prediction half of the next filter step and the point the hold moves towards.
  if (has_belief_) tracker_.prepare();
}

void ControlLoop::filter_step(const PoseSample* pose, double now_s) {
  // The prediction is usually ready, made by prepare() after the previous target went out;
  // the tracker's update is then only the update through h (filter::step bit for bit).
  const bool ahead = tracker_.prepared();
  if (!tracker_.prepare().ok()) {  // filter::step's predict_failed: the belief is kept
    ++counters_.filter_failures;
    return;
  }
  if (pose == nullptr) {  // predict only: the prediction is the new belief
    tracker_.predict_to(tracker_.step() + 1);
    if (smoother_.on()) smoother_.decay();
    ++counters_.predict_steps;
    return;
  }
  for (int i = 0; i < 3; ++i) pi_(i) = pose->position[i];
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) Spi_(r, c) = pose->cov[3 * r + c];
  if (smoother_.on()) before_ = tracker_.prediction_mean().head(before_.size());
  // Re-acquisition on the loop's clock: poses may come faster or slower than the model's period,
  // so the gate opens after gate_reacquire_s without an accepted pose, not after a step count.
  tracker_.open_gate_if_quiet(now_s - last_accepted_s_, opt_.gate_reacquire_s);
  const filter::StepResult res = tracker_.update(pi_, Spi_);
  if (res.ok()) {
    last_accepted_s_ = now_s;
    if (smoother_.on()) smoother_.correct(before_, tracker_.mean().head(before_.size()));
    ++counters_.filter_steps;
    if (ahead) ++counters_.prepared_steps;
  } else if (res.code == filter::StepCode::gated) {  // predicted through, as a dropout
    if (smoother_.on()) smoother_.decay();
    ++counters_.gated_poses;
  } else {
    ++counters_.filter_failures;
  }
  counters_.reacquisitions = tracker_.reacquisitions();
  counters_.phase_slips = tracker_.slips();
}

void ControlLoop::cycle(double now_s, const PoseSample* poses, int n, TargetSample& out) {
  ingest(now_s, poses, n);
  emit(now_s, out);
}

void ControlLoop::ingest(double now_s, const PoseSample* poses, int n) {
  if (poses == nullptr || n <= 0) return;
  tracking_.update(now_s, true);
  pose_seq_ = poses[n - 1].seq;
  pose_utime_ = poses[n - 1].utime;
  int first = 0;
  bool stepped = false;
  if (!has_belief_) {
    // The first pose starts the belief at the prior (no update), as `tandem predict` does.
    has_belief_ = true;
    tracker_.reset(model_.initial_mean, model_.initial_cov);
    first = 1;
    stepped = true;
    started_now_ = true;
    model_clock_s_ = 0.0;
    last_accepted_s_ = now_s;
  }
  if (opt_.clock == StepClock::per_pose) {
    const int todo = n - first;
    const int start = todo > kMaxStepsPerCycle ? n - kMaxStepsPerCycle : first;
    counters_.superseded_poses += start - first;
    for (int i = start; i < n; ++i) filter_step(&poses[i], now_s);
    stepped = stepped || todo > 0;
  } else if (n > first) {
    // Timer clock: the newest pose waits for the next model-period step; older ones (and a
    // pose still waiting) are superseded.
    counters_.superseded_poses += (n - first - 1) + (has_held_ ? 1 : 0);
    held_ = poses[n - 1];
    has_held_ = true;
  }
  if (stepped) {
    last_step_s_ = now_s;
    emits_since_step_ = 0;
  }
}

void ControlLoop::emit(double now_s, TargetSample& out) {
  ++counters_.cycles;
  const Mode mode = tracking_.update(now_s, false);  // right after ingest(now_s): tracking
  const double period = bundle_.period;
  bool stepped = false;
  if ((mode == Mode::tracking || mode == Mode::predict_only) && has_belief_) {
    if (opt_.clock == StepClock::per_pose) {
      // In predict-only mode the model's clock runs on: one prediction per model period.
      if (mode == Mode::predict_only && now_s - last_step_s_ >= period) {
        filter_step(nullptr, now_s);
        stepped = true;
      }
    } else if (!started_now_) {
      model_clock_s_ += opt_.loop_period_s;
      int steps = 0;
      while (model_clock_s_ >= period - 1e-12 && steps < kMaxStepsPerCycle) {
        model_clock_s_ -= period;
        const bool use = has_held_ && mode == Mode::tracking;
        filter_step(use ? &held_ : nullptr, now_s);
        has_held_ = has_held_ && !use;
        ++steps;
        stepped = true;
      }
      if (model_clock_s_ >= period) model_clock_s_ = 0.0;  // overrun: drop the debt
    }
    if (stepped) {
      last_step_s_ = now_s;
      emits_since_step_ = 0;
    }
  }
  started_now_ = false;

  // The joint target before validation.
  const Eigen::Ref<const Eigen::VectorXd> rest = validator_.rest();
  if (mode == Mode::human_lost && history_.size() > 0) {
    target_ = history_.last();
    ++counters_.targets_held;
  } else if (has_belief_) {
    target_ = rest;
    const double alpha = opt_.clock == StepClock::timer
                             ? model_clock_s_ / period
                             : static_cast<double>(emits_since_step_) * opt_.loop_period_s / period;
    // m_k + α (m̂_{k+1|k} − m_k) (α = 0: m_k itself; m̂ is prepared only when needed), then the
    // correction still owed.
    const double used = tracker_.hold(alpha, joints_);
    last_alpha_ = used;
    const Eigen::Index Q = joints_.size();
    joints_sd_ = tracker_.cov().diagonal().head(Q).cwiseMax(0.0).cwiseSqrt();
    if (smoother_.on()) smoother_.apply(used, joints_, joints_sd_);
    for (std::size_t j = 0; j < joint_index_.size(); ++j) target_(joint_index_[j]) = joints_(static_cast<Eigen::Index>(j));
  } else {
    target_ = rest;
  }

  validate::validate(validator_, vws_, target_, history_, opt_.policy);
  history_.push(vws_.output);

  out.pose_seq = pose_seq_;
  out.pose_utime = pose_utime_;
  out.task_id = has_belief_ ? task_ : -1;
  out.mode = static_cast<std::int8_t>(mode);
  for (int i = 0; i < kYumiJoints; ++i) {
    out.position[i] = vws_.output(i);
    out.velocity[i] = vws_.velocity(i);
    out.sigma[i] = 0.0;
    out.limit_flags[i] = static_cast<std::int8_t>(vws_.flags[static_cast<std::size_t>(i)]);
  }
  if (has_belief_ && mode != Mode::human_lost)
    for (std::size_t j = 0; j < joint_index_.size(); ++j) out.sigma[joint_index_[j]] = joints_sd_(static_cast<Eigen::Index>(j));
  ++emits_since_step_;
}

void ControlLoop::hold(double /*now_s*/, TargetSample& out) {
  ++counters_.cycles;
  ++counters_.targets_held;
  if (history_.size() > 0)
    target_ = history_.last();
  else
    target_ = validator_.rest();
  validate::validate(validator_, vws_, target_, history_, opt_.policy);
  history_.push(vws_.output);
  out.pose_seq = pose_seq_;
  out.pose_utime = pose_utime_;
  out.task_id = -1;
  out.mode = static_cast<std::int8_t>(Mode::human_lost);
  for (int i = 0; i < kYumiJoints; ++i) {
    out.position[i] = vws_.output(i);
    out.velocity[i] = vws_.velocity(i);
    out.sigma[i] = 0.0;
    out.limit_flags[i] = static_cast<std::int8_t>(vws_.flags[static_cast<std::size_t>(i)]);
  }
}

void ControlLoop::continue_from(const ControlLoop& previous) {
  if (&previous != this) history_ = previous.history_;  // same sizes: no allocation
  reset();
}

}  // namespace tandem::runtime
