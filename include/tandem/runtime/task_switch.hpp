#pragma once
/// @file
/// Task switching for tandemd's `--task auto` (docs/daemon.md, "Task recognition"): the online
/// task recogniser in front of one ControlLoop per task. No I/O, time is an argument, so it is
/// tested like ControlLoop (test/runtime/test_task_switch.cpp).
///
/// Model / workspace: the bundle, its TaskRecognizer and the validator are shared read-only;
/// TaskSwitchingLoop owns the per-task loops, the recogniser's workspace and the pose buffers,
/// all sized at construction. `cycle()` allocates nothing and never throws.
///
/// Automatic mode, per accepted pose (its position is the recogniser's observation):
///  - **unknown** (no task decided for this person yet): the pose goes to the recogniser and
///    into the person's pose buffer, never to a filter. The published target is the safe one,
///    task_id −1 and σ 0: the robot does not move. Until the first decision since start-up it
///    waits at rest (the active loop without poses: mode 0, waiting); after that it holds its
///    last target (ControlLoop::hold: mode 3, hold; a motion in progress ramps down within the
///    acceleration limit). It does not drive back to rest: a joint-space path from a hand-over
///    pose to rest can leave the TCP box, where the validator stops the arm (seen with the
///    validator's default box), which is no safer than holding.
///  - **a task d is decided**: d's loop continues from the active loop's published targets
///    (ControlLoop::continue_from: the limits hold across the switch), its belief restarts at
///    d's prior N(m₀, P₀) on the person's first buffered pose, and (`replay`, default on) the
///    buffered poses are replayed through d's filter, oldest first, at most replay_per_cycle()
///    per cycle, with newer poses queued behind them; once the queue is empty the poses go straight
///    to d's loop, exactly as with a fixed task. Without replay, d's belief starts at the
///    deciding pose. (With the timer clock replay is off: that clock steps on the newest pose.)
///  - **another task takes over** (the decision rule allows it while the window fills): the
///    same, from the new task's prior, replaying the whole buffer.
///  - **the decision is withdrawn** (unknown again; η can change only while the window fills):
///    back to the safe mode (hold).
///  - **novelty** (`novelty`, default on): every pose's position also goes through each task's
///    filter in a recognise::NoveltyMonitor, run in prepare() (off the pose → target path, on
///    the newest pose of the cycle, at the pose's own time `utime`); the classifiers' decision d
///    is followed there, after the monitor saw the pose (a cycle without prepare() has it
///    followed at the next ingest; a caller that never calls prepare() has no novelty test
///    and its decisions followed in ingest), and taken only when task d's
///    filter explains the motion then, better than any other task's by the monitor's margin, else the robot
///    stays in the safe mode until both hold;
///    a decision taken stays (NoveltyMonitor::veto). Its filters step only while the test can
///    still matter and the loop has time: not during a catch-up, and not once a task is decided
///    and the recognition window is complete (the classifiers' decision cannot change then).
///  - **a new person**: a pose that arrives more than `lost_after_s` after the previous one
///    (the loop's human-lost time) starts a new stream: the recogniser restarts (window empty,
///    unknown) and so does the buffer; the robot holds until the new person's task is decided.
/// In automatic mode every target carries the newest received pose's seq and utime (it answers
/// that pose, also while unknown or while older poses are replayed), so pose_seq never goes back.
/// Fixed mode (a task index given, no recogniser): one ControlLoop, cycle() forwards to it; the
/// belief is that task with probability 1.

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "tandem/model/bundle.hpp"
#include "tandem/recognise/novelty_monitor.hpp"
#include "tandem/recognise/task_recognizer.hpp"
#include "tandem/runtime/control_loop.hpp"
#include "tandem/validate/validator.hpp"

namespace tandem::runtime {

/// Task index meaning "let the recogniser decide".
inline constexpr int kAutoTask = -1;
/// Most tasks a TaskBelief carries (automatic mode requires no more).
inline constexpr int kMaxBeliefTasks = 32;
/// Most buffered poses replayed into the decided task's filter per cycle (as ControlLoop's own
/// cap on filter steps per cycle): 4 per 4 ms cycle, i.e. up to 1000 poses/s at 250 Hz. Fewer
/// when the tasks' steps are dear: as many as fit in kReplayShare of the loop period at the
/// models' estimated step cost (TaskModel::estimated_step_us), at least 1 — a catch-up must not
/// make the cycle overrun (pose → target latency).
inline constexpr int kReplayPerCycle = 4;
inline constexpr double kReplayShare = 0.4;

struct TaskSwitchOptions {
  bool replay = true;      ///< replay the person's buffered poses through the decided task's filter
  int buffer_poses = 1024; ///< poses kept per person (oldest dropped beyond), ≥ 1
  /// The novelty test (recognise::NoveltyMonitor): a decision stands only while the decided
  /// task's own filter explains the person's motion.
  bool novelty = true;
  recognise::NoveltyOptions novelty_options;
};

/// What the recogniser believes, as published in task_belief_t (trivially copyable, so the
/// daemon hands it through a LatestBox).
struct TaskBelief {
  std::int32_t tasks = 0;
  double probability[kMaxBeliefTasks] = {};  ///< one-vs-rest η_c (need not sum to 1; decides)
  double normalised[kMaxBeliefTasks] = {};   ///< η_c / Σ η (display only)
  std::int32_t decision = -1;                ///< decided task, −1 unknown
  double progress = 0.0;                     ///< fill of the recognition window, 0..1
  std::int64_t changes = 0;                  ///< decision changes so far (publish on change)
};

/// Counters of the switching itself (cumulative).
struct TaskSwitchCounters {
  std::int64_t recognised_poses = 0;  ///< poses given to the recogniser
  std::int64_t switches = 0;          ///< times a task's loop took over
  std::int64_t withdrawn = 0;         ///< decisions that went back to unknown
  std::int64_t persons = 0;           ///< streams started (first pose, or after a human-lost gap)
  std::int64_t replayed_poses = 0;    ///< buffered poses fed to a filter after a decision
  std::int64_t buffer_dropped = 0;    ///< poses dropped from a full buffer
  std::int64_t rejected_poses = 0;    ///< poses with NaN/Inf (the daemon's pose check stops them first)
  std::int64_t novelty_vetoes = 0;    ///< times the novelty test turned the classifiers' decision to unknown
};

class TaskSwitchingLoop {
 public:
  /// Fixed mode: `task` ≥ 0 and `recognizer` may be null (it is not used). Automatic mode:
  /// `task` = kAutoTask and `recognizer` the bundle's, whose tasks must be the bundle's (names,
  /// order) and whose channels its observation (3). The recognizer must outlive this object.
  /// @throws tandem::Error as ControlLoop does, or on a missing / mismatched recognizer, more
  ///         than kMaxBeliefTasks tasks in automatic mode, or buffer_poses < 1.
  TaskSwitchingLoop(const model::Bundle& bundle, int task, const recognise::TaskRecognizer* recognizer,
                    const validate::Validator& validator, ControlLoopOptions options,
                    TaskSwitchOptions switching = {});

  /// One cycle at `now_s` [s, monotonic] with the `n` poses accepted since the previous one
  /// (oldest first), as ControlLoop::cycle. Allocation-free; never throws.
  void cycle(double now_s, const PoseSample* poses, int n, TargetSample& out);
  /// cycle() in the two halves the LoopDriver calls (cycle = ingest, then emit): `ingest` feeds
  /// the poses to the recogniser (automatic mode) or the fixed task's loop; `emit` makes the
  /// target (safe mode, replay of the buffered window, or the decided task's loop).
  void ingest(double now_s, const PoseSample* poses, int n);
  void emit(double now_s, TargetSample& out);
  /// ControlLoop::prepare of the loop that made the last target; in automatic mode with the
  /// novelty test, also the monitor's step on the cycle's newest pose and the decision.
  void prepare();
  /// The filter worker thread of the active loop (null with one filter thread).
  filter::WorkerThread* filter_worker();

  bool automatic() const { return recognizer_ != nullptr; }
  /// The task whose filter drives the robot: the fixed task, the decided one, or −1 (unknown).
  int task() const { return automatic() ? decided_ : fixed_; }
  /// The recogniser's state (fixed mode: the fixed task with probability 1).
  void belief(TaskBelief& out) const;
  /// Decision changes so far (0 in fixed mode); the daemon publishes the belief when it moves.
  std::int64_t belief_changes() const { return counters_.switches + counters_.withdrawn; }
  /// The recogniser's workspace (automatic mode only; probabilities, window, decision).
  const recognise::RecognizerWorkspace* recognizer_state() const { return rws_.get(); }
  /// The novelty test (automatic mode with TaskSwitchOptions::novelty; else null).
  const recognise::NoveltyMonitor* novelty() const { return novelty_.get(); }
  /// Buffered poses replayed per cycle (kReplayPerCycle, or fewer for dear steps).
  int replay_per_cycle() const { return replay_per_cycle_; }
  /// True while buffered poses are still being replayed into the decided task's filter.
  bool catching_up() const { return catching_up_; }

  /// The active loop (the decided task's, or the one the safe-mode targets come from).
  const ControlLoop& active_loop() const { return *loops_[static_cast<std::size_t>(active_)]; }
  /// The active loop's mode; human_lost (3, hold) while the safe mode holds a target.
  Mode mode() const { return holding_ ? Mode::human_lost : active_loop().mode(); }
  /// Summed over every task's loop.
  LoopCounters counters() const;
  validate::ValidatorCounters limit_counters() const;
  const TaskSwitchCounters& switch_counters() const { return counters_; }
  const std::vector<int>& driven_joints() const { return active_loop().driven_joints(); }

 private:
  // A preallocated FIFO of poses that drops its oldest entry when full.
  struct PoseQueue {
    std::vector<PoseSample> slots;
    int head = 0, size = 0;
    bool push(const PoseSample& p);  // false when the oldest was dropped
    void pop_into(PoseSample* out, int k);
    void clear() { head = size = 0; }
  };
  void switch_to(int decision);
  void new_person();
  // The classifiers' decision with the novelty test applied, and the switch when it changed.
  void follow_decision();

  const model::Bundle& bundle_;
  const recognise::TaskRecognizer* recognizer_;
  ControlLoopOptions opt_;
  TaskSwitchOptions sw_;
  int fixed_ = -1;
  std::vector<std::unique_ptr<ControlLoop>> loops_;  // per task (fixed mode: only that task)
  std::unique_ptr<recognise::RecognizerWorkspace> rws_;
  std::unique_ptr<recognise::NoveltyMonitor> novelty_;
  Eigen::VectorXd y_, novelty_y_;
  Eigen::MatrixXd novelty_cov_;
  double novelty_t_ = 0.0;
  bool vetoed_ = false;       // the novelty test holds the classifiers' decision back
  bool novelty_due_ = false;  // a pose of this cycle waits for the novelty monitor (prepare())
  bool prepared_ = false;     // prepare() has been called: the novelty test runs, decisions follow there
  PoseQueue stream_, pending_;  // this person's poses; poses waiting for the active loop
  std::vector<PoseSample> batch_;
  int active_ = 0, decided_ = -1;
  int replay_per_cycle_ = kReplayPerCycle;
  bool catching_up_ = false, seen_pose_ = false;
  bool ever_decided_ = false, holding_ = false;
  double last_pose_s_ = 0.0;
  std::int64_t last_seq_ = -1, last_utime_ = 0;  // newest pose received
  TaskSwitchCounters counters_;
};

}  // namespace tandem::runtime
