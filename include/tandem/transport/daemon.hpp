#pragma once
/// @file
/// tandemd's runtime: the LCM I/O thread and the timed real-time loop around a ControlLoop.
///
/// Threads and hand-offs (no locks between them):
///  - I/O thread: owns the LCM instance. Decodes each pose on the pose channel into a
///    preallocated message (undecodable / wrong fingerprint rejected and counted), checks it
///    (non-finite, covariance not symmetric PSD, bad quaternion, stale, future-dated, out of
///    order: rejected and counted) and pushes accepted poses into an SPSC ring. It pops the
///    loop's targets from another ring, encodes them into a preallocated buffer and publishes
///    them in order; it assembles and publishes status and task belief at the status rate.
///  - loop thread (SCHED_FIFO when permitted, memory locked when permitted): waits on a timerfd
///    (its next deadline) and on an eventfd the I/O thread signals per accepted pose; each
///    wake-up is one LoopDriver::wake (drain the ring; when the PublishClock says a target is
///    due, step the newest pose and emit the target: one per loop period, on the pose's
///    arrival when its period is free), then it pushes the target and wakes the I/O thread
///    through another eventfd. After start-up it allocates nothing.
///  - the I/O thread runs SCHED_FIFO one priority below the loop when permitted (it is on the
///    pose → target path); the filter's worker thread (filter_threads = 2) two below.
/// The daemon stops when `stop` becomes true (SIGINT/SIGTERM in tandemd) or after run_for_s.

#include <atomic>
#include <memory>
#include <string>

#include "tandem/transport/daemon_config.hpp"

namespace tandem::transport {

class Daemon {
 public:
  /// Loads the model bundle and the URDF, checks that the model's joints are URDF joints and
  /// opens LCM. @throws tandem::Error with one clear reason when anything is wrong.
  explicit Daemon(const DaemonConfig& config);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  /// Runs until `stop` is set or run_for_s elapses; returns 0 on a clean stop.
  int run(const std::atomic<bool>& stop);

  /// One line per start-up fact (model, task, joints driven, URDF, LCM URL), for tandemd to
  /// print. Whether SCHED_FIFO and mlockall were obtained is printed on stderr by run().
  std::string startup_report() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace tandem::transport
