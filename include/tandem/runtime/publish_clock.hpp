#pragma once
/// @file
/// When tandemd publishes a joint target: once per loop period T (the EGM cycle, 4 ms at
/// 250 Hz), at a time within the period chosen by the poses. Pure logic on times (seconds of
/// the loop's monotonic clock) with no clock of its own, so it is tested deterministically.
///
/// Time is cut into slots [t₀ + kT, t₀ + (k+1)T). Each slot gets exactly one target:
///  - mode `on_pose` (default): the target is published the moment a pose arrives while the
///    slot is still free (the pose is stepped through the filter then, so that target is the
///    one computed from it). A pose that arrives while the slot is taken waits for the next
///    slot; at that slot's start it is published at once, unless the pose stream says a newer
///    pose is due in the first half of the slot (last arrival + smoothed inter-arrival time
///    ≤ slot start + T/2): then the slot waits for that pose and publishes on its arrival (or,
///    should it not come, at the slot's end). A slot in which no pose arrives publishes at its end
///    (the fixed-rate tick) the belief's own extrapolation, predict-only or held target.
///    A tracker at or above the loop rate thus gets a steady stream at the tracker's phase,
///    each target published within a filter step of its pose; a slower tracker gets its poses'
///    targets on arrival and the ticks in between (spacing then varies within (0, 2T)).
///  - mode `tick`: every target at a slot's end (the fixed-phase 250 Hz stream, a pose waits up
///    to T for its target).
/// A wake-up later than a slot's end publishes that slot's target late (no burst of catch-up
/// targets); slots that passed entirely unpublished are counted as overruns.
///
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace tandem::runtime {

enum class PublishMode { on_pose, tick };

struct PublishClockOptions {
  double period_s = 0.004;     ///< loop period T (> 0)
  PublishMode mode = PublishMode::on_pose;
};

class PublishClock {
 public:
  explicit PublishClock(PublishClockOptions o = {}) : o_(o) {}

  /// Slot 0 begins at t0.
  void start(double t0) {
    t0_ = t0;
    slot_ = 0;
    used_ = late_ = owed_ = arrived_now_ = false;
    wait_until_ = kNever;
  }

  /// First call of every wake-up at `now`: closes the slots that ended. When the current slot
  /// ended unpublished, its target is owed now (publish_now() says so).
  void advance(double now) {
    arrived_now_ = false;
    const std::int64_t k = slot_of(now);
    if (k <= slot_) return;
    late_ = !used_;
    overruns_ += k - slot_ - 1;
    slot_ = k;
    used_ = false;
    wait_until_ = kNever;
    if (owed_ && !late_) {
      // A pose that arrived while the previous slot was taken: publish it now, or wait for a
      // newer one that the stream says is due early in this slot.
      const double begin = slot_start(k);
      const double expected = last_arrival_ + interval_;
      wait_until_ = (o_.mode == PublishMode::on_pose && interval_ > 0.0 && expected <= begin + 0.5 * o_.period_s)
                        ? kNever  // until that pose arrives, or at the latest the slot's end
                        : begin;
    }
  }

  /// A pose that arrived at `arrival_s` was drained in this wake-up (once per pose, oldest
  /// first): a target is owed to it.
  void on_arrival(double arrival_s) {
    if (has_arrival_) {
      const double d = std::max(0.0, arrival_s - last_arrival_);
      interval_ = interval_ > 0.0 ? interval_ + (d - interval_) / 8.0 : d;
    }
    has_arrival_ = true;
    last_arrival_ = arrival_s;
    owed_ = arrived_now_ = true;
  }

  /// Whether to publish a target now (after advance() and the wake-up's on_arrival()s).
  bool publish_now(double now) const {
    if (late_) return true;
    if (used_ || o_.mode == PublishMode::tick) return false;
    if (arrived_now_) return true;
    return owed_ && now >= wait_until_;
  }

  /// A target was published (at the time of the last advance()).
  void on_published() {
    if (late_)
      late_ = false;  // the slot that ended is served; the current one stays free
    else
      used_ = true;
    owed_ = arrived_now_ = false;
    wait_until_ = kNever;
  }

  /// When to wake up next if no pose arrives: the end of the slot, or the end of a wait.
  double next_wake() const {
    const double end = slot_start(slot_ + 1);
    if (!used_ && owed_ && wait_until_ < end) return wait_until_;
    return end;
  }

  std::int64_t slot() const { return slot_; }
  double slot_start(std::int64_t k) const { return t0_ + static_cast<double>(k) * o_.period_s; }
  /// Slots that passed with no target at all (the loop woke more than a period late).
  std::int64_t overruns() const { return overruns_; }
  /// Smoothed time between pose arrivals [s] (0 until two poses arrived).
  double pose_interval() const { return interval_; }
  /// Arrival time of the newest pose (0 before the first).
  double last_arrival() const { return last_arrival_; }
  /// True when the current slot's target went out (a pose arriving now waits for the next).
  bool slot_used() const { return used_; }
  const PublishClockOptions& options() const { return o_; }

 private:
  static constexpr double kNever = std::numeric_limits<double>::infinity();
  std::int64_t slot_of(double t) const {
    // A wake-up scheduled for a slot's start may be computed a few ulps early; 1 ns of slack.
    return static_cast<std::int64_t>(std::floor((t - t0_ + 1e-9) / o_.period_s));
  }

  PublishClockOptions o_;
  double t0_ = 0.0;
  std::int64_t slot_ = 0, overruns_ = 0;
  bool used_ = false;         // the current slot has its target
  bool late_ = false;         // the slot that just ended still owes its target
  bool owed_ = false;         // a pose arrived that no target has answered yet
  bool arrived_now_ = false;  // ... and it was drained in this wake-up
  double wait_until_ = kNever;
  bool has_arrival_ = false;
  double last_arrival_ = 0.0, interval_ = 0.0;
};

}  // namespace tandem::runtime
