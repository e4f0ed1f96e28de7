#include "tandem/runtime/task_switch.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "tandem/core/error.hpp"

namespace tandem::runtime {

bool TaskSwitchingLoop::PoseQueue::push(const PoseSample& p) {
  const int cap = static_cast<int>(slots.size());
  bool kept_all = true;
  if (size == cap) {  // full: drop the oldest
    head = (head + 1) % cap;
    --size;
    kept_all = false;
  }
  slots[static_cast<std::size_t>((head + size) % cap)] = p;
  ++size;
  return kept_all;
}

void TaskSwitchingLoop::PoseQueue::pop_into(PoseSample* out, int k) {
  const int cap = static_cast<int>(slots.size());
  for (int i = 0; i < k; ++i) out[i] = slots[static_cast<std::size_t>((head + i) % cap)];
  head = (head + k) % cap;
  size -= k;
}

TaskSwitchingLoop::TaskSwitchingLoop(const model::Bundle& bundle, int task,
                                     const recognise::TaskRecognizer* recognizer,
                                     const validate::Validator& validator, ControlLoopOptions options,
                                     TaskSwitchOptions switching)
    : bundle_(bundle),
      recognizer_(task == kAutoTask ? recognizer : nullptr),
      opt_(options),
      sw_(switching) {
  const int T = static_cast<int>(bundle.tasks.size());
  if (task != kAutoTask) {
    if (task < 0 || task >= T)
      throw Error("task switch: task index " + std::to_string(task) + " does not exist (the model has " +
                  std::to_string(T) + " tasks)");
    fixed_ = task;
    loops_.resize(static_cast<std::size_t>(T));
    loops_[static_cast<std::size_t>(task)] = std::make_unique<ControlLoop>(bundle, task, validator, options);
    active_ = task;
    return;
  }
  if (recognizer_ == nullptr)
    throw Error("task switch: automatic task selection needs the model's task recognizer, and it has none");
  if (T < 2) throw Error("task switch: automatic task selection needs at least 2 tasks");
  if (T > kMaxBeliefTasks)
    throw Error("task switch: automatic task selection handles at most " + std::to_string(kMaxBeliefTasks) +
                " tasks, the model has " + std::to_string(T));
  if (recognizer_->tasks() != T)
    throw Error("task switch: the recognizer has " + std::to_string(recognizer_->tasks()) +
                " tasks, the model " + std::to_string(T));
  for (int c = 0; c < T; ++c)
    if (recognizer_->task_names()[static_cast<std::size_t>(c)] != bundle.tasks[static_cast<std::size_t>(c)].label)
      throw Error("task switch: recognizer task " + std::to_string(c) + " is '" +
                  recognizer_->task_names()[static_cast<std::size_t>(c)] + "', the model's is '" +
                  bundle.tasks[static_cast<std::size_t>(c)].label + "'");
  if (recognizer_->window().channels != 3)
    throw Error("task switch: the recognizer reads " + std::to_string(recognizer_->window().channels) +
                " channels; tandemd's pose carries a 3-D position");
  if (sw_.buffer_poses < 1) throw Error("task switch: buffer_poses must be >= 1");
  if (opt_.clock == StepClock::timer) sw_.replay = false;  // that clock steps on the newest pose only
  for (int c = 0; c < T; ++c) loops_.push_back(std::make_unique<ControlLoop>(bundle, c, validator, options));
  double step_us = 0.0;
  for (const auto& t : bundle.tasks) step_us = std::max(step_us, t.estimated_step_us);
  if (step_us > 0.0)
    replay_per_cycle_ = std::clamp(static_cast<int>(kReplayShare * opt_.loop_period_s * 1e6 / step_us), 1, kReplayPerCycle);
  rws_ = std::make_unique<recognise::RecognizerWorkspace>(*recognizer_);
  if (sw_.novelty) novelty_ = std::make_unique<recognise::NoveltyMonitor>(bundle, sw_.novelty_options);
  y_.resize(3);
  novelty_y_.resize(3);
  novelty_cov_.resize(3, 3);
  stream_.slots.resize(static_cast<std::size_t>(sw_.buffer_poses));
  pending_.slots.resize(static_cast<std::size_t>(sw_.buffer_poses));
  batch_.resize(static_cast<std::size_t>(sw_.buffer_poses));
  active_ = 0;
}

void TaskSwitchingLoop::new_person() {
  rws_->reset();
  if (novelty_) novelty_->reset();
  novelty_due_ = vetoed_ = false;
  stream_.clear();
  pending_.clear();
  catching_up_ = false;
  if (decided_ >= 0) {
    ++counters_.withdrawn;
    loops_[static_cast<std::size_t>(active_)]->reset();  // safe mode: waiting, rest target
    decided_ = -1;
  }
  ++counters_.persons;
}

void TaskSwitchingLoop::switch_to(int decision) {
  if (decision < 0) {
    // Withdrawn: the active loop forgets the person and publishes the rest target again.
    loops_[static_cast<std::size_t>(active_)]->reset();
    decided_ = -1;
    pending_.clear();
    catching_up_ = false;
    ++counters_.withdrawn;
    return;
  }
  ControlLoop& next = *loops_[static_cast<std::size_t>(decision)];
  next.continue_from(*loops_[static_cast<std::size_t>(active_)]);
  active_ = decided_ = decision;
  ever_decided_ = true;
  if (sw_.replay) {
    pending_ = stream_;  // same capacity: copies the entries, no allocation
    counters_.replayed_poses += pending_.size;
  } else {
    pending_.clear();
  }
  catching_up_ = pending_.size > 0;
  ++counters_.switches;
}

void TaskSwitchingLoop::cycle(double now_s, const PoseSample* poses, int n, TargetSample& out) {
  ingest(now_s, poses, n);
  emit(now_s, out);
}

void TaskSwitchingLoop::ingest(double now_s, const PoseSample* poses, int n) {
  if (poses == nullptr || n < 0) n = 0;
  if (!automatic()) {
    loops_[static_cast<std::size_t>(fixed_)]->ingest(now_s, poses, n);
    return;
  }
  if (novelty_due_ && prepared_) {  // prepare() was not called after the last cycle: its decision without the monitor
    novelty_due_ = false;
    follow_decision();
  }
  if (n > 0) {
    if (!seen_pose_ || now_s - last_pose_s_ > opt_.tracking.lost_after_s) new_person();
    seen_pose_ = true;
    last_pose_s_ = now_s;
    last_seq_ = poses[n - 1].seq;
    last_utime_ = poses[n - 1].utime;
  }
  for (int i = 0; i < n; ++i) {
    const PoseSample& p = poses[i];
    for (int c = 0; c < 3; ++c) y_(c) = p.position[c];
    if (!y_.allFinite()) {
      ++counters_.rejected_poses;
      continue;
    }
    // observe() throws only on a size or workspace mismatch, which the constructor excluded.
    recognise::observe(*recognizer_, *rws_, y_);
    ++counters_.recognised_poses;
    // With the novelty test (run by prepare()) the classifiers' decision is followed there, once
    // the monitor has seen the pose: `tandem recognize` vetoes sample k with the averages of k.
    // A caller that never calls prepare() has no novelty test, and the decision is followed here.
    if (!novelty_ || !prepared_) follow_decision();
    if (novelty_) {  // the newest pose of the cycle, for prepare()
      novelty_y_ = y_;
      for (int i = 0; i < 9; ++i) novelty_cov_(i / 3, i % 3) = p.cov[i];
      // The pose's own time of measurement, as `tandem recognize` has the stream's times: the
      // averages' weights (and the monitor's step) then do not depend on when the pose arrived.
      novelty_t_ = 1e-6 * static_cast<double>(p.utime);
      novelty_due_ = true;
    }
    if (!stream_.push(p)) ++counters_.buffer_dropped;
    if (decided_ >= 0 && !pending_.push(p)) ++counters_.buffer_dropped;
  }
}

void TaskSwitchingLoop::emit(double now_s, TargetSample& out) {
  if (!automatic()) {
    loops_[static_cast<std::size_t>(fixed_)]->emit(now_s, out);
    return;
  }
  ControlLoop& loop = *loops_[static_cast<std::size_t>(active_)];
  holding_ = decided_ < 0 && ever_decided_;
  if (decided_ < 0) {  // safe mode: no filter; at rest until a first decision, then hold
    if (holding_)
      loop.hold(now_s, out);
    else
      loop.cycle(now_s, nullptr, 0, out);
  } else {
    const int k = catching_up_ ? std::min(pending_.size, replay_per_cycle_) : pending_.size;
    pending_.pop_into(batch_.data(), k);
    if (pending_.size == 0) catching_up_ = false;
    loop.cycle(now_s, batch_.data(), k, out);
  }
  // The target answers the newest pose received (also while unknown or replaying older ones).
  if (seen_pose_) {
    out.pose_seq = last_seq_;
    out.pose_utime = last_utime_;
  }
}

void TaskSwitchingLoop::follow_decision() {
  const int d = rws_->decision;
  const int final = novelty_ ? novelty_->veto(d, decided_) : d;
  const bool vetoed = final != d;
  if (vetoed && !vetoed_) ++counters_.novelty_vetoes;
  vetoed_ = vetoed;
  if (final != decided_) switch_to(final);
}

void TaskSwitchingLoop::prepare() {
  loops_[static_cast<std::size_t>(automatic() ? active_ : fixed_)]->prepare();
  prepared_ = true;
  if (novelty_due_) {
    novelty_due_ = false;
    if (recognise::novelty_observes(decided_, *rws_) && !catching_up_) novelty_->observe(novelty_t_, novelty_y_, novelty_cov_);
    follow_decision();
  }
}

filter::WorkerThread* TaskSwitchingLoop::filter_worker() {
  return loops_[static_cast<std::size_t>(automatic() ? active_ : fixed_)]->filter_worker();
}

void TaskSwitchingLoop::belief(TaskBelief& out) const {
  const int T = std::min(static_cast<int>(bundle_.tasks.size()), kMaxBeliefTasks);
  out.tasks = T;
  if (automatic()) {
    for (int c = 0; c < T; ++c) {
      out.probability[c] = rws_->probability(c);
      out.normalised[c] = rws_->distribution(c);
    }
    out.decision = decided_;
    out.progress = rws_->tracker.progress(recognizer_->window());
  } else {
    for (int c = 0; c < T; ++c) out.probability[c] = out.normalised[c] = c == fixed_ ? 1.0 : 0.0;
    out.decision = fixed_;
    out.progress = 1.0;
  }
  out.changes = belief_changes();
}

LoopCounters TaskSwitchingLoop::counters() const {
  LoopCounters s;
  for (const auto& l : loops_)
    if (l) s += l->counters();
  return s;
}

validate::ValidatorCounters TaskSwitchingLoop::limit_counters() const {
  validate::ValidatorCounters s;
  for (const auto& l : loops_)
    if (l) s += l->limit_counters();
  return s;
}

}  // namespace tandem::runtime
