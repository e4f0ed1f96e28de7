#include "tandem/transport/daemon.hpp"

#include <dirent.h>
#include <poll.h>
#include <pthread.h>
#include <sched.h>
#include <sys/eventfd.h>
#include <sys/mman.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <lcm/lcm-cpp.hpp>
#include <sstream>
#include <tandem/daemon_status_t.hpp>
#include <tandem/human_pose_t.hpp>
#include <tandem/joint_target_t.hpp>
#include <tandem/task_belief_t.hpp>
#include <thread>
#include <vector>

#include "tandem/core/error.hpp"
#include "tandem/io/message_decode.hpp"
#include "tandem/io/pose_check.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/recognise/model_file.hpp"
#include "tandem/runtime/control_loop.hpp"
#include "tandem/runtime/latency_histogram.hpp"
#include "tandem/runtime/latest_box.hpp"
#include "tandem/runtime/loop_driver.hpp"
#include "tandem/runtime/loop_stats.hpp"
#include "tandem/runtime/spsc_ring.hpp"
#include "tandem/runtime/task_switch.hpp"
#include "tandem/validate/validator.hpp"

namespace tandem::transport {
// The real-time core (runtime/) this I/O shell drives, and the message checks (io/).
using runtime::ControlLoopOptions, runtime::kAutoTask, runtime::kYumiJoints, runtime::LatencyHistogram,
    runtime::LatestBox, runtime::LoopCounters, runtime::LoopDriver, runtime::LoopStats, runtime::Mode,
    runtime::PoseSample, runtime::PublishClockOptions, runtime::SpscRing, runtime::StepClock,
    runtime::TargetSample, runtime::TaskBelief, runtime::TaskSwitchingLoop, runtime::TimingSummary;
using io::accept, io::decode_into, io::DecodeStatus, io::PoseCheck, io::PoseCheckConfig, io::SourceOrder,
    io::SourceTable, io::validate_pose;
namespace {

constexpr std::size_t kPoseRing = 1024;    // accepted poses waiting for the loop
constexpr std::size_t kTargetRing = 4096;  // targets waiting for the I/O thread (16 s at 250 Hz)

std::int64_t wall_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

double mono_s(const timespec& t) { return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec); }

double mono_now() {
  timespec t{};
  clock_gettime(CLOCK_MONOTONIC, &t);
  return mono_s(t);
}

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

// Thread ids of this process (/proc/self/task), to find the threads a library starts.
std::vector<pid_t> thread_ids() {
  std::vector<pid_t> ids;
  if (DIR* d = ::opendir("/proc/self/task")) {
    while (const dirent* e = ::readdir(d))
      if (e->d_name[0] != '.') ids.push_back(static_cast<pid_t>(std::atol(e->d_name)));
    ::closedir(d);
  }
  return ids;
}

std::string percentiles(const LatencyHistogram& h) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "%.0f / %.0f / %.0f", h.quantile(0.5), h.quantile(0.99), h.max());
  return buf;
}

std::string default_urdf() {
  // <prefix>/lib/libtandem.so → <prefix>/share/tandem/urdf/yumi.urdf; else the source tree's.
  for (const char* c : {"share/tandem/urdf/yumi.urdf", "../share/tandem/urdf/yumi.urdf"}) {
    const char* prefix = std::getenv("COLCON_PREFIX_PATH");
    if (prefix != nullptr) {
      std::string p = std::string(prefix);
      p = p.substr(0, p.find(':'));
      const std::filesystem::path cand = std::filesystem::path(p) / "tandem" / c;
      if (std::filesystem::exists(cand)) return cand.string();
    }
  }
#ifdef TANDEM_SOURCE_URDF
  return TANDEM_SOURCE_URDF;
#else
  return "urdf/yumi.urdf";
#endif
}

validate::Validator make_validator(const DaemonConfig& cfg) {
  validate::ValidatorConfig vc;
  vc.period = 1.0 / cfg.rate_hz;
  vc.position_margin = cfg.limit_margin;
  vc.acceleration_limit = cfg.accel_limit;
  vc.rest.assign(cfg.rest.begin(), cfg.rest.end());
  for (auto& arm : vc.arms) {
    arm.check_workspace = true;
    arm.box_lower = Eigen::Vector3d(cfg.workspace_min[0], cfg.workspace_min[1], cfg.workspace_min[2]);
    arm.box_upper = Eigen::Vector3d(cfg.workspace_max[0], cfg.workspace_max[1], cfg.workspace_max[2]);
  }
  return validate::Validator::from_urdf_file(cfg.urdf.empty() ? default_urdf() : cfg.urdf, vc);
}

int pick_task(const model::Bundle& b, const recognise::TaskRecognizer* recognizer, const std::string& name) {
  if (b.tasks.empty()) throw Error("tandemd: the model has no tasks");
  if (name == "auto") {
    if (b.tasks.size() == 1) return 0;
    if (!recognizer)
      throw Error("tandemd: the model has " + std::to_string(b.tasks.size()) +
                  " tasks and no task recognizer (trained with --no-recognizer?): choose one with --task");
    return kAutoTask;
  }
  for (std::size_t i = 0; i < b.tasks.size(); ++i)
    if (b.tasks[i].label == name) return static_cast<int>(i);
  std::string all;
  for (const auto& t : b.tasks) all += (all.empty() ? "" : ", ") + t.label;
  throw Error("tandemd: task '" + name + "' is not in the model (tasks: " + all + ")");
}

}  // namespace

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

  Impl(const DaemonConfig& c, recognise::ModelFile m)
      : cfg(c),
        bundle(std::move(m.bundle)),
        validator(make_validator(c)),
        task(pick_task(bundle, m.recognizer.get(), c.task)),
        recognizer(task == kAutoTask ? std::move(m.recognizer) : nullptr),
        loop(bundle, task, recognizer.get(), validator, options(c)),
        lcm(c.lcm_url) {
    if (!lcm.good()) throw Error("tandemd: cannot open LCM at '" + c.lcm_url + "' (no multicast route?)");
    pose_cfg.max_age_us = static_cast<std::int64_t>(c.max_pose_age_s * 1e6);
    pose_cfg.max_future_us = static_cast<std::int64_t>(c.max_future_s * 1e6);
    if (const std::string why = pose_cfg.validate(); !why.empty()) throw Error("tandemd: " + why);
    wake_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    pose_fd = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    if (wake_fd < 0 || pose_fd < 0) throw Error(std::string("tandemd: eventfd failed: ") + std::strerror(errno));
    timer_fd = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
    if (timer_fd < 0) throw Error(std::string("tandemd: timerfd_create failed: ") + std::strerror(errno));
    tandem::joint_target_t probe;
    tx.resize(static_cast<std::size_t>(probe.getEncodedSize()) + 64);
    // Through LCM's C API with a plain callback: the C++ wrapper's member-function
    // subscription trips UBSan's vptr check inside lcm-cpp-impl.hpp.
    const std::vector<pid_t> before = thread_ids();
    if (lcm_subscribe(lcm.getUnderlyingLCM(), c.channel_pose.c_str(), &Impl::on_pose_c, this) == nullptr)
      throw Error("tandemd: cannot subscribe to '" + c.channel_pose + "'");
    // udpm receives in a thread of its own (select on the socket, then a pipe to lcm_handle):
    // it is on the pose path, so run() gives it the I/O thread's priority.
    for (const pid_t t : thread_ids())
      if (std::find(before.begin(), before.end(), t) == before.end()) lcm_threads.push_back(t);
  }
  ~Impl() {
    for (int fd : {wake_fd, pose_fd, timer_fd})
      if (fd >= 0) ::close(fd);
  }

  static ControlLoopOptions options(const DaemonConfig& c) {
    ControlLoopOptions o;
    o.loop_period_s = 1.0 / c.rate_hz;
    o.tracking = c.tracking;
    o.policy = c.policy == LimitPolicy::clamp ? validate::Policy::clamp : validate::Policy::hold;
    o.clock = StepClock::per_pose;
    o.filter_threads = c.filter_threads;
    o.correction_decay = c.correction_decay;
    return o;
  }

  // ---- I/O thread -------------------------------------------------------------------------
  static void on_pose_c(const lcm_recv_buf_t* rb, const char*, void* self) {
    static_cast<Impl*>(self)->on_pose(rb->data, rb->data_size, rb->recv_utime);
  }

  void on_pose(const void* data, std::size_t size, std::int64_t kernel_utime) {
    ++received;
    const DecodeStatus d = decode_into(data, size, pose_msg);
    if (d == DecodeStatus::wrong_fingerprint) {
      ++fingerprint;
      last_event = "rejected a message with another type's fingerprint";
      return;
    }
    if (d != DecodeStatus::ok) {
      ++undecodable;
      last_event = "rejected an undecodable pose message";
      return;
    }
    SourceOrder* order = sources.find(pose_msg.source_id);
    const PoseCheck pc = validate_pose(pose_msg, pose_cfg, wall_us(), order);
    switch (pc) {
      case PoseCheck::ok: break;
      case PoseCheck::non_finite: ++nonfinite; break;
      case PoseCheck::not_symmetric:
      case PoseCheck::not_psd: ++covariance; break;
      case PoseCheck::bad_quaternion: ++quaternion; break;
      case PoseCheck::future: ++future; break;
      case PoseCheck::stale: ++stale; break;
      case PoseCheck::out_of_order: ++out_of_order; break;
    }
    if (pc != PoseCheck::ok) {
      last_event = std::string("rejected a pose: ") + to_string(pc);
      return;
    }
    if (order == nullptr) {
      ++out_of_order;
      last_event = "rejected a pose: too many sources";
      return;
    }
    accept(pose_msg, *order);
    PoseSample s;
    s.utime = pose_msg.utime;
    s.seq = pose_msg.seq;
    s.recv_utime = wall_us();
    s.kernel_utime = kernel_utime;
    s.recv_s = mono_now();
    s.source_id = pose_msg.source_id;
    for (int i = 0; i < 3; ++i) s.position[i] = pose_msg.position[i];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) s.cov[3 * r + c] = pose_msg.position_cov[r][c];
    if (poses.push(s)) {
      ++accepted;
      const std::uint64_t one = 1;
      [[maybe_unused]] const ssize_t w = ::write(pose_fd, &one, sizeof one);
    } else {
      ++ring_full;
    }
  }

  void publish_target(const TargetSample& t) {
    tandem::joint_target_t m;
    m.utime = t.utime;
    m.seq = t.seq;
    m.pose_seq = t.pose_seq;
    m.pose_utime = t.pose_utime;
    m.task_id = t.task_id;
    m.mode = t.mode;
    for (int i = 0; i < kYumiJoints; ++i) {
      m.position[i] = t.position[i];
      m.velocity[i] = t.velocity[i];
      m.sigma[i] = t.sigma[i];
      m.limit_flags[i] = t.limit_flags[i];
    }
    m.valid = 1;
    const int n = m.encode(tx.data(), 0, static_cast<int>(tx.size()));
    if (n > 0 && lcm.publish(cfg.channel_target, tx.data(), static_cast<unsigned>(n)) == 0) ++published;
    const std::int64_t sent = wall_us();
    h_publish.add(static_cast<double>(sent - t.utime));
    if (t.answers_kernel_utime > 0) h_total.add(static_cast<double>(sent - t.answers_kernel_utime));
  }

  void publish_status(const LoopReport& r) {
    const std::int64_t now = wall_us();
    tandem::daemon_status_t s;
    s.utime = now;
    s.seq = status_seq;
    s.state = static_cast<std::int8_t>(1 + r.mode);  // 1 waiting, 2 tracking, 3 predict-only, 4 lost
    s.state_name = to_string(static_cast<Mode>(r.mode));
    if (task == kAutoTask && r.belief.decision < 0 && r.belief.progress > 0.0)
      s.state_name = "recognising the task (the robot waits or holds)";
    s.message = last_event;
    s.realtime_scheduling = rt_ok;
    s.memory_locked = lock_ok;
    s.cycles = r.loop.cycles;
    s.overruns = r.overruns;
    s.targets_published = published;
    s.targets_held = r.loop.targets_held;
    s.poses_received = received;
    s.poses_accepted = accepted;
    s.rejected_undecodable = undecodable;
    s.rejected_fingerprint = fingerprint;
    s.rejected_nonfinite = nonfinite;
    s.rejected_covariance = covariance;
    s.rejected_quaternion = quaternion;
    s.rejected_stale = stale;
    s.rejected_future = future;
    s.rejected_out_of_order = out_of_order;
    s.poses_dropped = ring_full;
    s.poses_superseded = r.loop.superseded_poses + r.flooded;
    s.limit_position = r.limit_position;
    s.limit_velocity = r.limit_velocity;
    s.limit_acceleration = r.limit_acceleration;
    s.limit_workspace = r.limit_workspace;
    s.limit_nonfinite = r.limit_nonfinite;
    s.filter_failures = r.loop.filter_failures;
    s.step_us_p50 = r.step.p50;
    s.step_us_p99 = r.step.p99;
    s.step_us_max = r.step.max;
    s.period_us_p50 = r.period.p50;
    s.period_us_p99 = r.period.p99;
    s.period_us_max = r.period.max;
    lcm.publish(cfg.channel_status, &s);

    if (task == kAutoTask) {
      publish_belief(r.belief, now);
      return;
    }
    tandem::task_belief_t b;
    b.utime = now;
    b.seq = status_seq++;
    b.num_tasks = static_cast<std::int32_t>(bundle.tasks.size());
    for (std::size_t i = 0; i < bundle.tasks.size(); ++i) {
      b.task_names.push_back(bundle.tasks[i].label);
      const double p = static_cast<int>(i) == task ? 1.0 : 0.0;  // fixed by configuration
      b.probability.push_back(p);
      b.normalised.push_back(p);
    }
    b.decision = task;
    b.decision_name = bundle.tasks[static_cast<std::size_t>(task)].label;
    b.observed_fraction = 1.0;
    lcm.publish(cfg.channel_belief, &b);
  }

  // task_belief_t from the recogniser's state (--task auto).
  void publish_belief(const TaskBelief& t, std::int64_t now) {
    tandem::task_belief_t b;
    b.utime = now;
    b.seq = status_seq++;
    b.num_tasks = t.tasks;
    for (int i = 0; i < t.tasks; ++i) {
      b.task_names.push_back(bundle.tasks[static_cast<std::size_t>(i)].label);
      b.probability.push_back(t.probability[i]);
      b.normalised.push_back(t.normalised[i]);
    }
    b.decision = t.decision;
    b.decision_name = t.decision >= 0 ? bundle.tasks[static_cast<std::size_t>(t.decision)].label : "unknown";
    b.observed_fraction = t.progress;
    if (t.changes != belief_changes) {
      belief_changes = t.changes;
      last_event = "task decision: " + b.decision_name;
    }
    lcm.publish(cfg.channel_belief, &b);
  }

  void drain_targets() {
    TargetSample t;
    while (targets.pop(t)) publish_target(t);
  }

  void io_thread() {
    pollfd fds[2];
    fds[0].fd = lcm.getFileno();
    fds[0].events = POLLIN;
    fds[1].fd = wake_fd;
    fds[1].events = POLLIN;
    LoopReport r;
    while (!loop_done.load(std::memory_order_acquire)) {
      fds[0].revents = fds[1].revents = 0;
      const int k = ::poll(fds, 2, 10);
      if (k > 0 && (fds[0].revents & POLLIN)) lcm.handle();
      if (k > 0 && (fds[1].revents & POLLIN)) {
        std::uint64_t v;
        [[maybe_unused]] const ssize_t got = ::read(wake_fd, &v, sizeof v);
      }
      drain_targets();
      if (reports.take(r)) publish_status(r);
    }
    drain_targets();
    if (reports.take(r)) publish_status(r);
  }

  // ---- loop thread --------------------------------------------------------------------------
  void try_realtime() {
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

  static PublishClockOptions clock_options(const DaemonConfig& c) {
    PublishClockOptions o;
    o.period_s = 1.0 / c.rate_hz;
    o.mode = c.publish;
    return o;
  }

  // Waits for the earlier of a pose (pose_fd) and `deadline` (timer_fd). Allocation-free.
  void wait_until(double deadline) {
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

  void loop_thread(const std::atomic<bool>& stop, double run_for_s) {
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
};

Daemon::Daemon(const DaemonConfig& config) {
  if (const std::string why = config.validate(); !why.empty()) throw Error("tandemd: settings: " + why);
  impl_ = std::make_unique<Impl>(config, recognise::load_model(config.model));
}

Daemon::~Daemon() = default;

int Daemon::run(const std::atomic<bool>& stop) {
  Impl& d = *impl_;
  d.loop_done.store(false);
  std::thread io([&d] {
    // The I/O thread is on the pose → target path too (it receives the pose and publishes the
    // target): one priority below the loop when permitted, so other processes cannot delay it.
    if (d.cfg.realtime) {
      sched_param sp{};
      sp.sched_priority = d.cfg.priority > 1 ? d.cfg.priority - 1 : 1;
      const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
      if (e != 0) std::fprintf(stderr, "tandemd: I/O thread: SCHED_FIFO refused (%s)\n", std::strerror(e));
      for (const pid_t t : d.lcm_threads) {
        const int r = sched_setscheduler(t, SCHED_FIFO, &sp);
        if (r == 0)
          std::fprintf(stderr, "tandemd: LCM receive thread at SCHED_FIFO %d\n", sp.sched_priority);
        else
          std::fprintf(stderr, "tandemd: LCM receive thread: SCHED_FIFO refused (%s)\n", std::strerror(errno));
      }
    }
    d.io_thread();
  });
  std::thread rt([&d, &stop] {
    d.try_realtime();
    std::fprintf(stderr, "tandemd: %s\ntandemd: %s\n", d.rt_note.c_str(), d.lock_note.c_str());
    d.loop_thread(stop, d.cfg.run_for_s);
  });
  rt.join();
  d.loop_done.store(true, std::memory_order_release);
  io.join();
  if (d.h_compute.count() > 0)
    std::fprintf(stderr,
                 "tandemd: pose -> target path, %lld targets made on a pose's arrival, us p50 / p99 / max:\n"
                 "tandemd:   kernel receive -> I/O thread (LCM's receive thread, pipe, decode, checks)  %s\n"
                 "tandemd:   I/O thread -> loop thread wakes (eventfd; a pose that waits for its slot too)  %s\n"
                 "tandemd:   loop: filter step + target + validation, handed to the I/O thread  %s\n"
                 "tandemd:   hand-off -> published (every target: eventfd, I/O thread, encode, sendmsg)  %s\n"
                 "tandemd:   kernel receive of the pose -> its target sent  %s\n",
                 static_cast<long long>(d.h_compute.count()), percentiles(d.h_receive).c_str(),
                 percentiles(d.h_handoff).c_str(), percentiles(d.h_compute).c_str(),
                 percentiles(d.h_publish).c_str(), percentiles(d.h_total).c_str());
  return 0;
}

std::string Daemon::startup_report() const {
  const Impl& d = *impl_;
  std::ostringstream os;
  os << "tandemd: model " << d.cfg.model << " (" << d.bundle.tasks.size() << " tasks, period "
     << d.bundle.period << " s), task "
     << (d.task == kAutoTask ? std::string("auto (recognised from the start of each person's motion)")
                             : "'" + d.bundle.tasks[static_cast<std::size_t>(d.task)].label + "'")
     << "\n"
     << "tandemd: drives " << d.loop.driven_joints().size() << " of " << kYumiJoints
     << " YuMi joints, validated against " << (d.cfg.urdf.empty() ? default_urdf() : d.cfg.urdf) << "\n"
     << "tandemd: LCM " << d.cfg.lcm_url << ", poses on " << d.cfg.channel_pose << ", targets on "
     << d.cfg.channel_target << " at " << d.cfg.rate_hz << " Hz\n";
  if (d.cfg.correction_decay > 0.0)
    os << "tandemd: corrections smoothed (decay " << d.cfg.correction_decay << " per filter step)\n";
  return os.str();
}

}  // namespace tandem::transport
