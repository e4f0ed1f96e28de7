#pragma once
// Private to libtandem: the daemon's state, Daemon::Impl, and what its parts share.
// daemon.cpp builds it (the model, the validator, LCM) and runs the two threads;
// daemon_io.cpp is the I/O thread (poses in, targets, status and belief out); daemon_loop.cpp
// is the real-time loop thread that drives runtime::LoopDriver.
#include <sys/types.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <string>
#include <tandem/human_pose_t.hpp>
#include <tandem/joint_preview_t.hpp>
#include <tandem/joint_target_t.hpp>
#include <vector>

#include "tandem/io/message_decode.hpp"
#include "tandem/io/pose_check.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/recognise/model_file.hpp"
#include "tandem/runtime/control_loop.hpp"
#include "tandem/runtime/latency_histogram.hpp"
#include "tandem/runtime/latest_box.hpp"
#include "tandem/runtime/loop_driver.hpp"
#include "tandem/runtime/loop_stats.hpp"
#include "tandem/runtime/preview_planner.hpp"
#include "tandem/runtime/spsc_ring.hpp"
#include "tandem/runtime/task_switch.hpp"
#include "tandem/transport/daemon.hpp"
#include "tandem/validate/validator.hpp"
#include "wall_clock.hpp"

namespace tandem::transport {
// The real-time core (runtime/) this I/O shell drives, and the message checks (io/).
using runtime::ControlLoopOptions, runtime::kAutoTask, runtime::kYumiJoints, runtime::LatencyHistogram,
    runtime::LatestBox, runtime::LoopCounters, runtime::LoopDriver, runtime::LoopStats, runtime::Mode,
    runtime::PoseSample, runtime::PublishClockOptions, runtime::SpscRing, runtime::StepClock,
    runtime::TargetSample, runtime::TaskBelief, runtime::TaskSwitchingLoop, runtime::TimingSummary;
using io::accept, io::decode_into, io::DecodeStatus, io::PoseCheck, io::PoseCheckConfig, io::SourceOrder,
    io::SourceTable, io::validate_pose;

namespace detail {

constexpr std::size_t kPoseRing = 1024;    // accepted poses waiting for the loop
constexpr std::size_t kTargetRing = 4096;  // targets waiting for the I/O thread (16 s at 250 Hz)

// The wall clock is wall_us() (wall_clock.hpp: µs since the epoch, the messages' utime);
// CLOCK_MONOTONIC in s:
inline double mono_s(const timespec& t) { return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec); }

inline double mono_now() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return mono_s(t);
}

// What the loop reports at the status rate (trivially copyable, through a LatestBox).
struct LoopReport {
  std::int8_t mode = 0;
  LoopCounters loop;
  std::int64_t overruns = 0, targets_dropped = 0, flooded = 0;
  std::int64_t limit_position = 0, limit_velocity = 0, limit_acceleration = 0, limit_workspace = 0,
               limit_nonfinite = 0;
  TimingSummary step, period;
  TaskBelief belief;  // the recogniser's state (task switching)
};

}  // namespace detail

using detail::kPoseRing, detail::kTargetRing, detail::LoopReport, detail::mono_now, detail::wall_us;

// The daemon's state: the model, the loop, LCM, the rings between the threads, the counters.
struct Daemon::Impl {
  DaemonConfig cfg;
  model::Bundle bundle;
  validate::Validator validator;
  int task;
  std::shared_ptr<const recognise::TaskRecognizer> recognizer;  // --task auto with >= 2 tasks
  TaskSwitchingLoop loop;
  lcm::LCM lcm;
  PoseCheckConfig pose_cfg;
  SourceTable sources;
  SpscRing<PoseSample> poses{kPoseRing};
  SpscRing<TargetSample> targets{kTargetRing};
  LatestBox<LoopReport> reports;
  // The look-ahead preview (--preview-points): made by the loop thread, published by the I/O one.
  runtime::PreviewPlanner preview;
  LatestBox<runtime::PreviewSample> previews;
  runtime::PreviewSample preview_made;  // the loop thread's (60 kB: not on its stack)
  int wake_fd = -1;   // loop → I/O thread: targets to publish
  int pose_fd = -1;   // I/O thread → loop: a pose was accepted
  int timer_fd = -1;  // the loop's next deadline (absolute, CLOCK_MONOTONIC)
  std::atomic<bool> loop_done{false};
  std::string rt_note, lock_note;
  bool rt_ok = false, lock_ok = false;
  std::vector<pid_t> lcm_threads;  // started by LCM on subscribing (udpm: its receive thread)

  // Where the pose → target time goes (µs), for targets made on a pose's arrival; written by
  // one thread each, printed after both stopped (docs/daemon.md, "Where the time goes").
  LatencyHistogram h_receive, h_handoff, h_compute;  // loop thread
  LatencyHistogram h_publish, h_total;               // I/O thread

  // I/O-thread state.
  tandem::human_pose_t pose_msg;
  std::vector<std::uint8_t> tx;
  std::int64_t received = 0, accepted = 0, undecodable = 0, fingerprint = 0, nonfinite = 0,
               covariance = 0, quaternion = 0, stale = 0, future = 0, out_of_order = 0,
               ring_full = 0, published = 0, status_seq = 0, belief_changes = 0;
  std::string last_event = "started";
  // One commander per channel (docs/daemon.md): this daemon's id, the end of its start-up
  // listening window (wall µs, set when the I/O thread starts), and what it saw.
  std::int64_t commander_id = 0, listen_until_us = 0, foreign_targets = 0, targets_withheld = 0;
  bool yielded = false;
  tandem::joint_target_t target_msg;  // decoded from the target channel (fixed-size: no heap)
  tandem::joint_preview_t preview_msg;  // its arrays sized once, to preview_points
  runtime::PreviewSample preview_out;   // taken from `previews`
  std::vector<std::uint8_t> preview_tx;
  std::int64_t previews_published = 0;

  Impl(const DaemonConfig& c, recognise::ModelFile m);
  ~Impl();
  static ControlLoopOptions options(const DaemonConfig& c);

  // ---- I/O thread (daemon_io.cpp) ----------------------------------------------------------
  static void on_pose_c(const lcm_recv_buf_t* rb, const char*, void* self);
  void on_pose(const void* data, std::size_t size, std::int64_t kernel_utime);
  static void on_target_c(const lcm_recv_buf_t* rb, const char*, void* self);
  void on_target(const void* data, std::size_t size);
  void publish_target(const TargetSample& t);
  void publish_status(const LoopReport& r);
  void publish_belief(const TaskBelief& t, std::int64_t now);
  void publish_preview(const runtime::PreviewSample& p);
  void drain_targets();
  void io_thread();

  // ---- loop thread (daemon_loop.cpp) -------------------------------------------------------
  void try_realtime();
  static PublishClockOptions clock_options(const DaemonConfig& c);
  void wait_until(double deadline);
  void loop_thread(const std::atomic<bool>& stop, double run_for_s);
};

}  // namespace tandem::transport
