// The daemon's loop thread: real-time scheduling and locked memory when permitted, and the loop
// that wakes on poses and deadlines, drives runtime::LoopDriver and hands the targets to the
// I/O thread.
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <ctime>
#include <string>

#include "daemon_impl.hpp"

namespace tandem::transport {
namespace {

timespec to_timespec(double s) {
  timespec t{};
  t.tv_sec = static_cast<time_t>(std::floor(s));
  t.tv_nsec = static_cast<long>(std::llround((s - std::floor(s)) * 1e9));
  if (t.tv_nsec >= 1000000000L) {
    t.tv_nsec -= 1000000000L;
    ++t.tv_sec;
  }
  return t;
}

}  // namespace

void Daemon::Impl::try_realtime() {
  if (!cfg.realtime) {
    rt_note = "real-time scheduling not requested (--realtime false)";
    lock_note = "memory not locked (--realtime false)";
    return;
  }
  sched_param sp{};
  sp.sched_priority = cfg.priority;
  const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  rt_ok = e == 0;
  rt_note = rt_ok ? "SCHED_FIFO priority " + std::to_string(cfg.priority)
                  : std::string("SCHED_FIFO refused (") + std::strerror(e) + "): running with normal scheduling";
  if (rt_ok && loop.filter_worker() != nullptr) {
    // The filter's worker thread: real time too, below the I/O thread (its spin after a job
    // must not keep the I/O thread from sending the target).
    static int worker_priority;
    worker_priority = cfg.priority > 2 ? cfg.priority - 2 : 1;
    loop.filter_worker()->post(
        [](void* p) {
          sched_param w{};
          w.sched_priority = *static_cast<int*>(p);
          pthread_setschedparam(pthread_self(), SCHED_FIFO, &w);
        },
        &worker_priority);
    loop.filter_worker()->wait();
    rt_note += ", filter worker thread at " + std::to_string(worker_priority);
  }
  lock_ok = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
  lock_note = lock_ok ? "memory locked (mlockall)"
                      : std::string("mlockall refused (") + std::strerror(errno) + "): memory may be paged";
}

PublishClockOptions Daemon::Impl::clock_options(const DaemonConfig& c) {
  PublishClockOptions o;
  o.period_s = 1.0 / c.rate_hz;
  o.mode = c.publish;
  return o;
}

// Waits for the earlier of a pose (pose_fd) and `deadline` (timer_fd). Allocation-free.
void Daemon::Impl::wait_until(double deadline) {
  itimerspec its{};
  its.it_value = to_timespec(deadline);
  if (its.it_value.tv_sec == 0 && its.it_value.tv_nsec == 0) its.it_value.tv_nsec = 1;  // 0 disarms
  timerfd_settime(timer_fd, TFD_TIMER_ABSTIME, &its, nullptr);
  pollfd fds[2];
  fds[0].fd = timer_fd;
  fds[0].events = POLLIN;
  fds[1].fd = pose_fd;
  fds[1].events = POLLIN;
  fds[0].revents = fds[1].revents = 0;
  // A timeout of one period bounds the wait even if the timer were missed.
  const int k = ::poll(fds, 2, static_cast<int>(std::ceil(2000.0 / cfg.rate_hz)));
  std::uint64_t v;
  if (k > 0 && (fds[0].revents & POLLIN)) {
    [[maybe_unused]] const ssize_t r = ::read(timer_fd, &v, sizeof v);
  }
  if (k > 0 && (fds[1].revents & POLLIN)) {
    [[maybe_unused]] const ssize_t r = ::read(pose_fd, &v, sizeof v);
  }
}

void Daemon::Impl::loop_thread(const std::atomic<bool>& stop, double run_for_s) {
  LoopDriver driver(loop, clock_options(cfg));
  const double spin_s = 1e-6 * cfg.spin_us;
  const auto window = static_cast<std::size_t>(std::max(1.0, cfg.rate_hz / cfg.status_rate_hz)) + 1;
  LoopStats step_stats(window), period_stats(window);
  const long status_every = std::max(1L, std::lround(cfg.rate_hz / cfg.status_rate_hz));
  const double start = mono_now();
  driver.start(start);
  double prev = -1.0;
  std::int64_t dropped = 0;
  TargetSample out;
  LoopReport rep;
  auto fill = [&] {
    loop.belief(rep.belief);
    rep.mode = static_cast<std::int8_t>(loop.mode());
    rep.loop = loop.counters();
    rep.overruns = driver.clock().overruns();
    rep.targets_dropped = dropped;
    rep.flooded = driver.counters().flooded + driver.counters().superseded;
    const auto& lc = loop.limit_counters();
    rep.limit_position = lc.position;
    rep.limit_velocity = lc.velocity;
    rep.limit_acceleration = lc.acceleration;
    rep.limit_workspace = lc.workspace;
    rep.limit_nonfinite = lc.nonfinite;
  };
  for (;;) {
    if (stop.load(std::memory_order_relaxed)) break;
    const double now = mono_now();
    if (run_for_s > 0.0 && now - start >= run_for_s) break;
    if (driver.wake(now, poses, out)) {
      const PoseSample* answered = driver.answered();
      out.answers_kernel_utime = answered != nullptr ? answered->kernel_utime : 0;
      out.utime = wall_us();
      if (!targets.push(out)) ++dropped;
      const std::uint64_t one = 1;
      [[maybe_unused]] const ssize_t w = ::write(wake_fd, &one, sizeof one);
      const double pushed = mono_now();
      step_stats.add(1e6 * (pushed - now));  // ingest + emit of the published target
      if (answered != nullptr) {
        if (answered->kernel_utime > 0) h_receive.add(static_cast<double>(answered->recv_utime - answered->kernel_utime));
        h_handoff.add(1e6 * (now - answered->recv_s));
        h_compute.add(1e6 * (pushed - now));
      }
      loop.prepare();  // the hold's one-step prediction, after the target is on its way
      // The look-ahead preview (--preview-points): at most one prediction per target, after it.
      if (preview.options().on()) {
        if (loop.mode() == Mode::tracking || loop.mode() == Mode::predict_only) {
          if (preview.tick(now, loop.active_loop(), out, preview_made)) {
            previews.put(preview_made);
            [[maybe_unused]] const ssize_t w2 = ::write(wake_fd, &one, sizeof one);
          }
        } else {
          preview.cancel();
        }
      }
      if (prev >= 0.0) period_stats.add(1e6 * (now - prev));
      prev = now;
      const bool belief_changed = loop.belief_changes() != rep.belief.changes;
      // Status and belief at the status rate; the belief at once on a new decision.
      if ((driver.counters().published - 1) % status_every == 0 || belief_changed) {
        fill();
        rep.step = step_stats.summarise(true);
        rep.period = period_stats.summarise(true);
        reports.put(rep);
      }
    }
    if (spin_s > 0.0 && !driver.clock().slot_used() && driver.clock().pose_interval() > 0.0) {
      // --spin-us: the next pose will be answered on arrival; be awake for it (sleep until
      // spin_us before its expected arrival, then poll the ring until it comes or spin_us
      // after), instead of being woken by the eventfd.
      const double expected = driver.clock().last_arrival() + driver.clock().pose_interval();
      const double deadline = driver.next_wake();
      double t = mono_now();
      if (t < expected + spin_s) {
        if (expected - spin_s > t) wait_until(std::min(deadline, expected - spin_s));
        t = mono_now();
        while (poses.empty() && t < expected + spin_s && t < deadline && !stop.load(std::memory_order_relaxed))
          t = mono_now();
        continue;
      }
    }
    wait_until(driver.next_wake());
  }
  fill();
  rep.step = step_stats.summarise(true);
  rep.period = period_stats.summarise(true);
  reports.put(rep);
}

}  // namespace tandem::transport
