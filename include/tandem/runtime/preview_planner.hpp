#pragma once
/// @file
/// tandemd's look-ahead preview (joint_preview_t, `tandemd --preview-points K`): the joint
/// targets of the next K loop periods as the task's model expects them, each with its σ, for a
/// controller that plans (MPC, a trajectory generator). Within the current model period they are
/// the targets the daemon publishes next if no pose comes meanwhile (its hold towards the
/// one-step prediction); beyond it, the predictions the next poses would be compared with.
///
/// What a preview is. It continues a published target: from the belief N(m_k, P_k) of that
/// target and its hold fraction α₀ (ControlLoop::last_hold_fraction), the task's dynamics model
/// predicts the steps k+1, …, k+S (filter::predict, no update: the person's motion continued as
/// the model expects it), and point j (j = 0 … K−1, one loop period T apart, the first one T
/// after the target) is the daemon's own first-order hold between the two model steps around
/// a_j = α₀ + (j+1) T / T_model: mean m_s + f (m_{s+1} − m_s), σ likewise between the steps' √P_ii,
/// s = ⌊a_j⌋, f = a_j − s. Each point is then validated like a target (validate::validate with
/// the clamp policy: URDF position limits, and velocity and acceleration limits from point to
/// point starting from the published targets' history), so a controller gets what the daemon
/// would really publish, flagged where clamped, never NaN. The command smoother's offset
/// (--correction-decay) is not in it: a preview is of the belief.
///
/// Real time. A preview costs S predictions through f (the main job: one second at 250 Hz is 20
/// model steps of 50 ms) and K validations; tick() does at most one prediction per call, after the
/// target is on its way (the daemon: after ControlLoop::prepare()), and the K validations (about
/// 1 µs each) with the last one. So a preview takes about S loop periods to make, and the loop's
/// pose → target path never waits for it. Allocation-free after construction (one filter
/// workspace per task, buffers for kMaxPreviewPoints points).
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tandem/filter/gp_adf.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/runtime/control_loop.hpp"
#include "tandem/validate/validator.hpp"

namespace tandem::runtime {

/// Most points a preview can have (one second at 250 Hz).
inline constexpr int kMaxPreviewPoints = 250;

struct PreviewOptions {
  /// K points per preview, in [0, kMaxPreviewPoints]; 0: no preview (the default).
  int points = 0;
  /// Previews per second, in (0, loop rate]; a preview starts at most this often.
  double rate_hz = 10.0;
  bool on() const { return points > 0; }
  /// "" when valid, else the reason.
  std::string validate() const;
};

/// One preview (trivially copyable: the loop thread hands it to the I/O thread through a
/// LatestBox, which encodes it as joint_preview_t).
struct PreviewSample {
  std::int64_t utime = 0;       ///< publication time (set by the caller)
  std::int64_t seq = 0;         ///< set by the caller
  std::int64_t target_seq = 0;  ///< the published target it continues
  std::int32_t task_id = -1;
  std::int8_t mode = 0;
  double period_s = 0.0;
  std::int32_t points = 0;
  double position[kMaxPreviewPoints][kYumiJoints] = {};
  double sigma[kMaxPreviewPoints][kYumiJoints] = {};
  std::int8_t limit_flags[kMaxPreviewPoints][kYumiJoints] = {};
};

class PreviewPlanner {
 public:
  /// @param bundle, validator  as the loop's; both must outlive the planner.
  /// @param loop_period_s       the loop's (and the validator's) period.
  /// @throws tandem::Error on invalid options.
  PreviewPlanner(const model::Bundle& bundle, const validate::Validator& validator, double loop_period_s,
                 PreviewOptions options);

  /// Called once after each published target `published` made by `loop` at `now_s` [s,
  /// monotonic]: starts a preview of that target when one is due (1/rate_hz after the previous
  /// start, and the loop tracks or predicts: a belief), else advances the one in progress by one
  /// prediction. Returns true when `out` received a finished preview (utime and seq are left to
  /// the caller). A failed prediction abandons the preview (counted). Allocation-free.
  bool tick(double now_s, const ControlLoop& loop, const TargetSample& published, PreviewSample& out);

  /// Abandons a preview in progress (the daemon: a task switch, a new person).
  void cancel() { busy_ = false; }
  const PreviewOptions& options() const { return opt_; }
  /// Previews finished, and abandoned (a prediction failed).
  std::int64_t made() const { return made_; }
  std::int64_t failed() const { return failed_; }
  /// Model steps a preview predicts: ⌈α₀ + K T / T_model⌉ with α₀ < 1, at most this.
  int max_steps() const { return max_steps_; }

 private:
  void finish(PreviewSample& out);

  const model::Bundle& bundle_;
  const validate::Validator& validator_;
  double loop_period_;
  PreviewOptions opt_;
  int max_steps_ = 0;
  std::vector<std::unique_ptr<filter::GpAdfWorkspace>> ws_;  // one per task (sized to its f)
  validate::ValidatorWorkspace vws_;
  validate::TargetHistory history_;
  Eigen::VectorXd m_, mp_, target_;
  Eigen::MatrixXd P_, Pp_;
  Eigen::MatrixXd step_mean_, step_sd_;  // J × (max_steps + 1): the driven joints at k, k+1, …
  std::vector<int> joint_index_;
  bool busy_ = false;
  int task_ = -1, steps_ = 0, done_ = 0;
  double alpha0_ = 0.0, next_due_ = -1e300;
  std::int64_t target_seq_ = 0;
  std::int8_t mode_ = 0;
  double base_[kYumiJoints] = {};
  std::int64_t made_ = 0, failed_ = 0;
};

}  // namespace tandem::runtime
