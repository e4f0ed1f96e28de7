#pragma once
/// @file
/// What tandemd's real-time thread does at each wake-up, without the waiting itself: drain the
/// accepted poses from the I/O thread's ring and, when the PublishClock says a target is due,
/// step the newest waiting pose(s) through the filter and emit the target. The daemon wakes it
/// on every pose (eventfd) and at next_wake() (timerfd); tests call it with simulated times,
/// so the whole wake-up path is checked deterministically.
///
/// Poses are stepped when their target is made, `max_steps` (default 1) newest at a time; the
/// older ones waiting are superseded (counted). A tracker no faster than the loop (its smoothed
/// pose interval ≥ 0.75 period, measured on the poses' own time stamps, and any tracker before
/// its second pose) has every pose stepped: one per target, or, when scheduling jitter
/// puts two in one period, all waiting ones (up to kMaxStepsWhenSlow) for that period's target,
/// so the filter never loses a pose of a slow stream; a faster tracker's poses that a newer one overtakes within the
/// period are not stepped: a step of the trained YuMi model costs ≈ 0.4 ms, and stepping poses
/// no target answers would delay the one that is answered (docs/daemon.md). A flood is thus
/// one step per period, whatever the rate.
///
/// Allocation-free after construction (test/runtime/test_no_alloc_loop.cpp).

#include <cstdint>
#include <vector>

#include "tandem/runtime/control_loop.hpp"
#include "tandem/runtime/publish_clock.hpp"
#include "tandem/runtime/spsc_ring.hpp"

namespace tandem::runtime {

/// Poses taken from the ring per wake-up at most (the newest are kept in a flood).
inline constexpr int kMaxPosesPerWake = 256;

struct DriverCounters {
  std::int64_t wakes = 0;
  std::int64_t published = 0;      ///< targets handed out
  std::int64_t flooded = 0;        ///< poses beyond kMaxPosesPerWake waiting, discarded (oldest)
  std::int64_t superseded = 0;     ///< poses not stepped: a newer one was stepped for the target
};

class LoopDriver {
 public:
  /// Poses stepped for one target when the tracker is no faster than the loop (see wake()).
  static constexpr int kMaxStepsWhenSlow = 4;
  /// `loop` (a ControlLoop or a TaskSwitchingLoop: anything with ingest(now, poses, n) and
  /// emit(now, out)) must outlive the driver; its loop period must equal the clock's.
  /// max_steps in [1, 4].
  template <class Loop>
  LoopDriver(Loop& loop, PublishClockOptions clock, int max_steps = 1)
      : LoopDriver(
            static_cast<void*>(&loop),
            [](void* l, double t, const PoseSample* p, int n) { static_cast<Loop*>(l)->ingest(t, p, n); },
            [](void* l, double t, TargetSample& o) { static_cast<Loop*>(l)->emit(t, o); }, clock, max_steps) {}

  /// Slot 0 starts at t0 [s, monotonic].
  void start(double t0);

  /// One wake-up at `now`: drains `in`; when a target is due, steps the newest waiting poses,
  /// emits the target with the next sequence number into `out` (utime left to the caller) and
  /// returns true.
  bool wake(double now, SpscRing<PoseSample>& in, TargetSample& out);

  /// When to wake up if no pose arrives.
  double next_wake() const { return clock_.next_wake(); }
  const PublishClock& clock() const { return clock_; }
  const DriverCounters& counters() const { return counters_; }
  /// Poses drained and waiting for the next target.
  int waiting() const { return n_; }
  /// The newest pose stepped for the target the last wake() published (valid until the next
  /// wake()), nullptr if that target stepped none (a tick, predict-only, hold).
  const PoseSample* answered() const { return answered_; }
  /// The tracker's smoothed pose interval [s] from the poses' own time stamps (utime), which
  /// decides whether every pose is stepped; 0 until two poses were drained. Arrival times
  /// would not do: poses that a stalled I/O thread reads in one burst arrive microseconds
  /// apart, and a burst of the first two poses would make a 100 Hz tracker look like a flood.
  double source_interval() const { return src_interval_s_; }

 private:
  using IngestFn = void (*)(void*, double, const PoseSample*, int);
  using EmitFn = void (*)(void*, double, TargetSample&);
  LoopDriver(void* loop, IngestFn ingest, EmitFn emit, PublishClockOptions clock, int max_steps);
  void* loop_;  // type-erased without allocation: two plain function pointers
  IngestFn ingest_;
  EmitFn emit_;
  double period_s_;
  PublishClock clock_;
  std::vector<PoseSample> batch_;  // ring buffer of the newest kMaxPosesPerWake drained poses
  int head_ = 0, n_ = 0;           // oldest at head_, n_ held
  std::vector<PoseSample> scratch_;
  int max_steps_;
  const PoseSample* answered_ = nullptr;
  std::int64_t seq_ = 0;
  DriverCounters counters_;
  std::int64_t last_src_utime_ = 0;  // source interval: the last drained pose's utime
  bool has_src_ = false;             // a pose was drained since start()
  bool has_interval_ = false;        // an interval was seen (the first sets the estimate)
  double src_interval_s_ = 0.0;
};

}  // namespace tandem::runtime
