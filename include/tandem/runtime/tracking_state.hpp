#pragma once
/// @file
/// What the daemon does when the person's poses stop arriving (issue "daemon", faults):
/// waiting (no pose yet) → tracking (poses arrive) → predict-only (no pose for a while: the
/// filter keeps predicting through its dynamics model, σ grows) → human lost (no pose for
/// longer: the last valid target is held) → tracking again as soon as a pose is accepted.
/// Pure logic on times, no clock of its own, so it is tested deterministically.

#include <cstdint>

namespace tandem::runtime {

/// Values match joint_target_t.mode on the wire.
enum class Mode : std::int8_t { waiting = 0, tracking = 1, predict_only = 2, human_lost = 3 };

const char* to_string(Mode m);

struct TrackingPolicy {
  /// No pose for longer than this (s): predict-only. Must be ≥ 0.
  double predict_after_s = 0.05;
  /// No pose for longer than this (s): human lost, hold the last target. Must be > predict_after_s.
  double lost_after_s = 0.5;
};

class TrackingState {
 public:
  explicit TrackingState(TrackingPolicy policy) : policy_(policy) {}

  /// Called once per cycle at time `now_s` (s); `pose_accepted` tells whether a new pose was
  /// accepted in this cycle. Returns the mode for this cycle.
  Mode update(double now_s, bool pose_accepted) {
    if (pose_accepted) {
      last_pose_s_ = now_s;
      has_pose_ = true;
      mode_ = Mode::tracking;
      return mode_;
    }
    if (!has_pose_) return mode_ = Mode::waiting;
    const double gap = now_s - last_pose_s_;
    if (gap > policy_.lost_after_s)
      mode_ = Mode::human_lost;
    else if (gap > policy_.predict_after_s)
      mode_ = Mode::predict_only;
    else
      mode_ = Mode::tracking;
    return mode_;
  }

  Mode mode() const { return mode_; }
  /// Forget the person (e.g. after a task switch): back to waiting.
  void reset() { has_pose_ = false; mode_ = Mode::waiting; }

 private:
  TrackingPolicy policy_;
  Mode mode_ = Mode::waiting;
  bool has_pose_ = false;
  double last_pose_s_ = 0.0;
};

inline const char* to_string(Mode m) {
  switch (m) {
    case Mode::waiting: return "waiting for human";
    case Mode::tracking: return "tracking";
    case Mode::predict_only: return "predict-only";
    case Mode::human_lost: return "human lost";
  }
  return "?";
}

}  // namespace tandem::runtime
