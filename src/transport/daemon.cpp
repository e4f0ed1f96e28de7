// The daemon's construction (model, validator, LCM subscription), its two threads started and
// joined (run), and the startup report. The threads: daemon_io.cpp and daemon_loop.cpp.
#include "tandem/transport/daemon.hpp"

#include <dirent.h>
#include <pthread.h>
#include <sched.h>
#include <sys/eventfd.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>
#include <sstream>
#include <tandem/joint_target_t.hpp>
#include <thread>
#include <vector>

#include "daemon_impl.hpp"
#include "tandem/core/error.hpp"

namespace tandem::transport {
namespace {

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

Daemon::Impl::Impl(const DaemonConfig& c, recognise::ModelFile m)
    : cfg(c),
      bundle(std::move(m.bundle)),
      validator(make_validator(c)),
      task(pick_task(bundle, m.recognizer.get(), c.task)),
      recognizer(task == kAutoTask ? std::move(m.recognizer) : nullptr),
      loop(bundle, task, recognizer.get(), validator, options(c)),
      lcm(c.lcm_url),
      preview(bundle, validator, 1.0 / c.rate_hz, runtime::PreviewOptions{c.preview_points, c.preview_rate_hz}) {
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
  if (c.preview_points > 0) {
    preview_msg.points = static_cast<std::int16_t>(c.preview_points);
    const auto K = static_cast<std::size_t>(c.preview_points);
    preview_msg.position.assign(K, std::vector<double>(runtime::kYumiJoints));
    preview_msg.sigma.assign(K, std::vector<double>(runtime::kYumiJoints));
    preview_msg.limit_flags.assign(K, std::vector<std::int8_t>(runtime::kYumiJoints));
    preview_tx.resize(static_cast<std::size_t>(preview_msg.getEncodedSize()) + 64);
  }
  // Through LCM's C API with a plain callback: the C++ wrapper's member-function
  // subscription trips UBSan's vptr check inside lcm-cpp-impl.hpp.
  const std::vector<pid_t> before = thread_ids();
  if (lcm_subscribe(lcm.getUnderlyingLCM(), c.channel_pose.c_str(), &Impl::on_pose_c, this) == nullptr)
    throw Error("tandemd: cannot subscribe to '" + c.channel_pose + "'");
  // Its own target channel: another commander there makes this daemon yield (docs/daemon.md).
  if (lcm_subscribe(lcm.getUnderlyingLCM(), c.channel_target.c_str(), &Impl::on_target_c, this) == nullptr)
    throw Error("tandemd: cannot subscribe to '" + c.channel_target + "'");
  std::random_device rd;
  commander_id = wall_us() * 256 + static_cast<std::int64_t>(rd() & 0xffu);
  // udpm receives in a thread of its own (select on the socket, then a pipe to lcm_handle):
  // it is on the pose path, so run() gives it the I/O thread's priority.
  for (const pid_t t : thread_ids())
    if (std::find(before.begin(), before.end(), t) == before.end()) lcm_threads.push_back(t);
}

Daemon::Impl::~Impl() {
  for (int fd : {wake_fd, pose_fd, timer_fd})
    if (fd >= 0) ::close(fd);
}

ControlLoopOptions Daemon::Impl::options(const DaemonConfig& c) {
  ControlLoopOptions o;
  o.loop_period_s = 1.0 / c.rate_hz;
  o.tracking = c.tracking;
  o.policy = c.policy == LimitPolicy::clamp ? validate::Policy::clamp : validate::Policy::hold;
  o.clock = StepClock::per_pose;
  o.filter_threads = c.filter_threads;
  o.correction_decay = c.correction_decay;
  o.gate_false_alarm = c.gate_false_alarm;
  o.gate_reacquire_s = c.gate_reacquire_s;
  o.gate_jump_factor = c.gate_jump_factor;
  o.gate_phase_slip = c.gate_phase_slip;
  return o;
}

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
     << d.cfg.channel_target << " at " << d.cfg.rate_hz << " Hz (commander id " << d.commander_id
     << ", listening " << d.cfg.commander_listen_s << " s first)\n";
  if (d.cfg.correction_decay > 0.0)
    os << "tandemd: corrections smoothed (decay " << d.cfg.correction_decay << " per filter step)\n";
  return os.str();
}

}  // namespace tandem::transport
