#pragma once
/// @file
/// The real-time part of tandemd, without any I/O: once per cycle it takes the poses accepted
/// since the previous cycle, runs the task's GP-ADF filter, turns the belief into a 14-joint YuMi
/// target, validates it against the URDF and writes what to publish. Deterministic (time is an
/// argument), so it is tested without LCM; the daemon drives it from its timer thread.
///
/// Model / workspace: the bundle and the validator are shared read-only; ControlLoop owns every
/// buffer (filter and validator workspaces, belief, history) and `cycle()` allocates nothing.
///
/// Behaviour per cycle, by tracking mode (tandem/runtime/tracking_state.hpp):
///  - waiting (no pose yet): publish the rest configuration (validated, so reached smoothly).
///  - tracking: the first pose starts the belief at the task's prior N(m₀, P₀) (no update, as
///    row 0 of `tandem predict`); each later pose is one filter step (predict through f, update
///    with the pose and its own covariance Σ_π). Clock `per_pose`: one step per accepted pose
///    (the model's period is the tracker's); clock `timer`: one step per model period, on the
///    newest pose. Between steps the target moves linearly from the belief mean m_k towards the
///    one-step prediction m̂_{k+1|k} (first-order hold on the model's own dynamics), so a model
///    period longer than the loop period gives no staircase.
///  - predict-only (no pose for `predict_after_s`): filter steps without update, σ grows.
///  - human lost (no pose for `lost_after_s`): the last valid target is held (the validator
///    ramps the motion down within the acceleration limit); poses resume tracking at once.
/// A filter step that fails keeps the previous belief (and is counted); the published target is
/// whatever the validator lets through, so NaN or a limit violation never leaves this class.
///
/// A cycle has two halves, callable apart: `ingest()` takes poses into the belief (the filter
/// steps) as soon as they arrive, `emit()` makes and validates one target to publish. tandemd
/// ingests on pose arrival and emits once per loop period (tandem/runtime/loop_driver.hpp);
/// `cycle()` is both at one time. The hold's position between steps counts targets, not time:
/// the j-th target emitted after a step is m_k + α(m̂_{k+1|k} − m_k), α = j·T_loop/T_model
/// (clamped to [0, 1]), so the first target after a step is the belief mean m_k itself, whenever
/// within its period it is published.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

#include "tandem/filter/correction_smoother.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/filter/tracker.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/runtime/tracking_state.hpp"
#include "tandem/validate/validator.hpp"

namespace tandem::runtime {

inline constexpr int kYumiJoints = 14;

/// An accepted human pose, as the I/O thread hands it to the loop (trivially copyable).
struct PoseSample {
  std::int64_t utime = 0;       ///< sender's time of measurement [µs]
  std::int64_t seq = -1;
  std::int64_t recv_utime = 0;  ///< when the daemon received it [µs]
  std::int64_t kernel_utime = 0;  ///< the kernel's receive stamp (SO_TIMESTAMP through LCM) [µs], 0 unknown
  double recv_s = 0.0;          ///< when the daemon received it [s, the loop's monotonic clock]
  std::int32_t source_id = 0;
  double position[3] = {0, 0, 0};
  double cov[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};  ///< row-major 3×3 Σ_π
};

/// One target to publish (trivially copyable; the I/O thread encodes it as joint_target_t).
struct TargetSample {
  std::int64_t utime = 0, seq = 0, pose_seq = -1, pose_utime = 0;
  std::int32_t task_id = -1;
  std::int8_t mode = 0;
  double position[kYumiJoints] = {};
  double velocity[kYumiJoints] = {};
  double sigma[kYumiJoints] = {};
  std::int8_t limit_flags[kYumiJoints] = {};
  /// Daemon book-keeping, not published: the kernel receive stamp [µs] of the pose this target
  /// was made for on its arrival (LoopDriver::answered()), 0 if none.
  std::int64_t answers_kernel_utime = 0;
};

enum class StepClock { per_pose, timer };

struct ControlLoopOptions {
  double loop_period_s = 0.004;  ///< must equal the validator's period
  StepClock clock = StepClock::per_pose;
  TrackingPolicy tracking;
  validate::Policy policy = validate::Policy::clamp;
  /// 1, or 2: the filter's moment matching shares its work with a persistent worker thread
  /// (filter::GpAdfWorkspace; results identical), which halves a step's time on two free cores.
  int filter_threads = 1;
  /// Command smoother (docs/daemon.md "Smoothed corrections"), γ in [0, 1); 0 (default) off.
  /// Each update's correction of the driven joints (predicted − posterior mean) is carried as an
  /// offset r ← γ (r + m̂_{k|k−1} − m_k), r ← γ r at a predict-only step, and the target is the
  /// belief's point plus r γ^α between steps (α the hold's fraction of the model period), its σ
  /// sqrt(P_ii + r_i²): a correction reaches the robot (1 − γ) at once and the rest over the next
  /// steps. The belief itself is not changed. The same filter::CorrectionSmoother as the
  /// evaluation's, per filter step.
  double correction_decay = 0.0;
  /// The tracker's innovation gate (filter::InnovationGate, docs/filter.md "Innovation gate"):
  /// its false-alarm rate (0: off) and the time without an accepted pose after which it opens
  /// (re-acquisition; 0: never), converted to steps with the model's period.
  double gate_false_alarm = filter::InnovationGate::kDefaultFalseAlarm;
  double gate_reacquire_s = filter::InnovationGate::kDefaultReacquireS;
  /// The gate's jump test (filter::InnovationGate::jump_factor; docs/filter.md "Jump test"): a
  /// pose farther from the previous one than this many times the demonstrations' largest step
  /// (plus its noise) is a glitch (0: off).
  double gate_jump_factor = filter::InnovationGate::kDefaultJumpFactor;
  /// The gate's phase-slip test (filter::InnovationGate::phase_slip; docs/filter.md "Phase slip"):
  /// a pose outside the gate whose innovation a phase error of at most this fraction of the motion
  /// explains is taken, not gated (0: off).
  double gate_phase_slip = filter::InnovationGate::kDefaultPhaseSlip;
};

/// Counters of the loop (read by the status publisher; written only by the loop thread).
struct LoopCounters {
  std::int64_t cycles = 0;
  std::int64_t filter_steps = 0;     ///< steps with an update
  std::int64_t predict_steps = 0;    ///< steps without an update (dropout)
  std::int64_t filter_failures = 0;  ///< steps whose status was not ok (belief kept)
  std::int64_t superseded_poses = 0; ///< accepted poses a timer-clocked step did not use
  std::int64_t targets_held = 0;     ///< cycles whose target was the held one
  /// Of filter_steps, those whose prediction through f was ready before the pose (made by
  /// prepare()): only the update through h was on the pose → target path.
  std::int64_t prepared_steps = 0;
  /// Poses the innovation gate turned away (predicted through, as a dropout), and the times it
  /// opened again for a person who really moved (filter::Tracker::reacquisitions()).
  std::int64_t gated_poses = 0;
  std::int64_t reacquisitions = 0;
  /// Poses outside the gate taken as phase slips (filter::Tracker::slips(): a person faster or
  /// slower than the filter, followed rather than gated).
  std::int64_t phase_slips = 0;

  /// Adds another loop's counts (the task-switching loop reports the sum over its tasks).
  LoopCounters& operator+=(const LoopCounters& o) {
    cycles += o.cycles;
    filter_steps += o.filter_steps;
    predict_steps += o.predict_steps;
    filter_failures += o.filter_failures;
    superseded_poses += o.superseded_poses;
    targets_held += o.targets_held;
    prepared_steps += o.prepared_steps;
    gated_poses += o.gated_poses;
    reacquisitions += o.reacquisitions;
    phase_slips += o.phase_slips;
    return *this;
  }
};

class ControlLoop {
 public:
  /// @throws tandem::Error when the task does not exist, the model's joint names are not URDF
  ///         joints of the validator, its observation is not 3-D, or the options are invalid.
  ControlLoop(const model::Bundle& bundle, int task, const validate::Validator& validator,
              ControlLoopOptions options);

  /// One cycle at time `now_s` [s, monotonic] with the `n` poses accepted since the previous
  /// cycle (oldest first). Writes the target into `out` (seq and utime are left to the caller).
  /// Allocation-free; never throws.
  void cycle(double now_s, const PoseSample* poses, int n, TargetSample& out);

  /// First half of a cycle: the `n` poses accepted at `now_s` (oldest first) enter the belief
  /// (per-pose clock: one filter step each, at most 4, the older ones superseded; timer clock:
  /// the newest is kept for the next model-period step). n = 0 does nothing. Allocation-free.
  void ingest(double now_s, const PoseSample* poses, int n);

  /// Second half: the target at `now_s` from the current belief (predict-only steps when they
  /// are due), validated, into `out` (seq and utime are left to the caller). Allocation-free.
  void emit(double now_s, TargetSample& out);

  /// Work a step leaves for later, done here if due: the one-step prediction
  /// N(m̂_{k+1|k}, P̂_{k+1|k}) = filter::predict of the current belief. It is both the point the
  /// hold moves towards and the first half of the next filter step: a pose then costs only
  /// filter::update (through h), bit-identical to filter::step. The daemon calls this after
  /// handing each target out, off the pose → target path; a step or a hold that finds no
  /// prediction of the current belief makes it itself. Any change of the belief (a step,
  /// predict-only, reset(), continue_from(), the first pose) voids it. Allocation-free.
  void prepare();

  /// Forget the person and the belief (task switch, restart): back to waiting.
  void reset();

  /// Task switch (TaskSwitchingLoop, task_switch.hpp): continue from the targets `previous`
  /// published, whose validator history becomes this loop's (so the velocity and acceleration
  /// limits hold across the switch), and forget the person and the belief as reset() does.
  /// `previous` must validate against the same validator. Allocation-free.
  void continue_from(const ControlLoop& previous);

  /// Safe mode of task switching: one cycle that publishes the last published target again
  /// (validated, so a motion in progress ramps down within the acceleration limit), as mode 3
  /// (hold) with task_id −1 and σ 0; the filter does not run. Use after reset(). Allocation-free.
  void hold(double now_s, TargetSample& out);

  Mode mode() const { return tracking_.mode(); }
  const LoopCounters& counters() const { return counters_; }
  const validate::ValidatorCounters& limit_counters() const { return vws_.counters; }
  const Eigen::VectorXd& belief_mean() const { return tracker_.mean(); }
  const Eigen::MatrixXd& belief_cov() const { return tracker_.cov(); }
  /// The filter's belief over time (the one filter::Tracker every path runs).
  const filter::Tracker& tracker() const { return tracker_; }
  int task() const { return task_; }
  /// The filter's worker thread (filter_threads = 2), e.g. to give it a real-time priority
  /// through WorkerThread::post; nullptr with one thread.
  filter::WorkerThread* filter_worker() { return tracker_.worker(); }
  /// Index in the 14 YuMi joints of each joint the model drives.
  const std::vector<int>& driven_joints() const { return joint_index_; }
  /// The task's model (the filter, the initial belief).
  const model::TaskModel& task_model() const { return model_; }
  /// True once a pose started the belief (until reset()).
  bool has_belief() const { return has_belief_; }
  /// The hold's fraction α of the model period in the last target made from the belief
  /// (m_k + α (m̂_{k+1|k} − m_k), 0 right after a step); where a look-ahead starts.
  double last_hold_fraction() const { return last_alpha_; }
  /// The published targets the validator's velocity and acceleration checks refer to.
  const validate::TargetHistory& history() const { return history_; }

 private:
  void filter_step(const PoseSample* pose, double now_s);  // nullptr: predict only

  const model::Bundle& bundle_;
  const model::TaskModel& model_;
  const validate::Validator& validator_;
  ControlLoopOptions opt_;
  int task_;
  std::vector<int> joint_index_;
  filter::Tracker tracker_;
  filter::CorrectionSmoother smoother_;  ///< the correction still owed (driven joints)
  validate::ValidatorWorkspace vws_;
  validate::TargetHistory history_;
  TrackingState tracking_;
  LoopCounters counters_;

  bool has_belief_ = false;
  Eigen::VectorXd pi_, target_;
  Eigen::VectorXd joints_, joints_sd_, before_;  ///< driven joints' command, its sd, the prediction's
  Eigen::MatrixXd Spi_;
  double last_step_s_ = 0.0;   ///< time of the last filter step
  double last_accepted_s_ = 0.0;  ///< time of the last pose the filter took (the gate's re-acquisition)
  double model_clock_s_ = 0.0; ///< timer clock: time owed to the model
  std::int64_t pose_seq_ = -1, pose_utime_ = 0;
  bool started_now_ = false;      ///< the belief was started by the last ingest (timer clock)
  bool has_held_ = false;         ///< timer clock: a pose waits for the next model-period step
  PoseSample held_;
  std::int64_t emits_since_step_ = 0;
  double last_alpha_ = 0.0;  ///< the hold's α in the last target from the belief
};

}  // namespace tandem::runtime
