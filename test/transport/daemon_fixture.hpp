#pragma once
// A tandemd process for end-to-end tests over real LCM: a collector of what it publishes
// (subscribed through LCM's C API with plain C callbacks: the C++ wrapper's member-function
// subscriptions trip UBSan's vptr check inside lcm-cpp-impl.hpp under the sanitizer build), a
// receiver thread, the spawned daemon, and a cleanup that kills it and joins the thread whatever
// the test does.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <lcm/lcm-cpp.hpp>
#include <mutex>
#include <optional>
#include <string>
#include <tandem/daemon_status_t.hpp>
#include <tandem/human_pose_t.hpp>
#include <tandem/joint_preview_t.hpp>
#include <tandem/joint_target_t.hpp>
#include <tandem/task_belief_t.hpp>
#include <thread>
#include <vector>

#include "tandem/io/message_decode.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/recognise/model_file.hpp"
#include "test_util.hpp"

extern char** environ;

namespace tandem::test {

/// The channels and the LCM URL of one test's daemon. Channels are named with a tag and the
/// process id; the URL is the loopback multicast group on the test's own UDP port (7690-7699,
/// apart from the Python client tests' 7800-7899 and bench-daemon.sh's 7681). Tests that ctest
/// runs in parallel then share neither a channel nor a socket: every process on a multicast
/// port receives every datagram sent to it, so the 10 kHz pose flood of one test on a shared
/// port would fill the other tests' socket buffers and cost them datagrams. Also gives the start
/// of tandemd's command line that names them. Needs the test target's TANDEM_DAEMON and
/// TANDEM_URDF definitions.
struct DaemonChannels {
  DaemonChannels(const std::string& tag, int port)
      : sfx("_" + tag + "_" + std::to_string(::getpid())),
        pose("POSE" + sfx),
        target("TARGET" + sfx),
        status("STATUS" + sfx),
        belief("BELIEF" + sfx),
        preview("PREVIEW" + sfx),
        url("udpm://239.255.76.67:" + std::to_string(port) + "?ttl=0") {}
  /// tandemd, the model file, the URDF, the LCM URL and the five channels; the test appends
  /// its own settings.
  std::vector<std::string> daemon_args(const std::string& model_path) const {
    return {TANDEM_DAEMON,    "--model",          model_path, "--urdf",           TANDEM_URDF,
            "--lcm-url",      url,                "--channel-pose", pose,         "--channel-target",
            target,           "--channel-status", status,     "--channel-belief", belief,
            "--channel-preview", preview};
  }
  std::string sfx, pose, target, status, belief, preview, url;
};

struct DaemonCollector {
  std::mutex mu;
  std::vector<tandem::joint_target_t> targets;
  std::vector<std::chrono::steady_clock::time_point> target_arrivals;  // one per target
  std::vector<tandem::task_belief_t> beliefs;
  std::vector<tandem::daemon_status_t> status;
  std::vector<tandem::joint_preview_t> previews;

  static void on_target(const lcm_recv_buf_t* rb, const char*, void* self) {
    auto* c = static_cast<DaemonCollector*>(self);
    tandem::joint_target_t t;
    if (io::decode_into(rb->data, rb->data_size, t) != io::DecodeStatus::ok) return;
    std::lock_guard<std::mutex> l(c->mu);
    c->targets.push_back(t);
    c->target_arrivals.push_back(std::chrono::steady_clock::now());
  }
  static void on_belief(const lcm_recv_buf_t* rb, const char*, void* self) {
    auto* c = static_cast<DaemonCollector*>(self);
    tandem::task_belief_t b;
    if (b.decode(rb->data, 0, static_cast<int>(rb->data_size)) < 0) return;
    std::lock_guard<std::mutex> l(c->mu);
    c->beliefs.push_back(b);
  }
  static void on_status(const lcm_recv_buf_t* rb, const char*, void* self) {
    auto* c = static_cast<DaemonCollector*>(self);
    tandem::daemon_status_t s;
    if (s.decode(rb->data, 0, static_cast<int>(rb->data_size)) < 0) return;
    std::lock_guard<std::mutex> l(c->mu);
    c->status.push_back(s);
  }
  static void on_preview(const lcm_recv_buf_t* rb, const char*, void* self) {
    auto* c = static_cast<DaemonCollector*>(self);
    tandem::joint_preview_t p;
    if (p.decode(rb->data, 0, static_cast<int>(rb->data_size)) < 0) return;
    std::lock_guard<std::mutex> l(c->mu);
    c->previews.push_back(p);
  }
  std::size_t target_count() {
    std::lock_guard<std::mutex> l(mu);
    return targets.size();
  }
};

/// Subscribes `col` to the daemon's channels on `lcm` and runs a receiver thread; spawn() starts
/// tandemd; stop() ends it with SIGTERM; the destructor kills a daemon still running and joins
/// the thread.
class DaemonRun {
 public:
  DaemonRun(lcm::LCM& lcm, DaemonCollector& col, const std::string& ch_target, const std::string& ch_status,
            const std::string& ch_belief = "", const std::string& ch_preview = "")
      : lcm_(lcm) {
    lcm_subscribe(lcm.getUnderlyingLCM(), ch_target.c_str(), &DaemonCollector::on_target, &col);
    lcm_subscribe(lcm.getUnderlyingLCM(), ch_status.c_str(), &DaemonCollector::on_status, &col);
    if (!ch_belief.empty())
      lcm_subscribe(lcm.getUnderlyingLCM(), ch_belief.c_str(), &DaemonCollector::on_belief, &col);
    if (!ch_preview.empty())
      lcm_subscribe(lcm.getUnderlyingLCM(), ch_preview.c_str(), &DaemonCollector::on_preview, &col);
    rx_ = std::thread([this] {
      while (!done_.load()) lcm_.handleTimeout(20);
    });
  }
  ~DaemonRun() {
    if (pid_ > 0 && ::kill(pid_, 0) == 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    join();
  }
  DaemonRun(const DaemonRun&) = delete;
  DaemonRun& operator=(const DaemonRun&) = delete;

  /// Starts `args` (args[0] the executable); true on success.
  bool spawn(std::vector<std::string> args) {
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    return posix_spawn(&pid_, argv[0], nullptr, nullptr, argv.data(), environ) == 0;
  }
  /// Waits up to 5 s for the first target; true when one came.
  bool wait_first_target(DaemonCollector& col) {
    for (int i = 0; i < 200 && col.target_count() == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(25));
    return col.target_count() > 0;
  }
  /// SIGTERM, wait for the exit, let the last messages arrive, stop the receiver. Returns the
  /// wait status (−1 if the daemon was not running).
  int stop() {
    int wstatus = -1;
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      if (::waitpid(pid_, &wstatus, 0) != pid_) wstatus = -1;
      pid_ = 0;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    join();
    return wstatus;
  }

 private:
  void join() {
    done_.store(true);
    if (rx_.joinable()) rx_.join();
  }
  lcm::LCM& lcm_;
  std::atomic<bool> done_{false};
  std::thread rx_;
  pid_t pid_ = 0;
};

/// One test's tandemd, from the model to its first target: its channels and URL, the test's LCM
/// instance on them, the model file, the collector and (after start()) the running daemon.
///   DaemonSession d("TAG", port);
///   if (!d.lcm.good()) GTEST_SKIP() << kNoMulticast;
///   ASSERT_TRUE(d.start(bundle, {"--flag", "value", ...})) << "tandemd published nothing";
inline const char* kNoMulticast = "no multicast route on loopback (run scripts/loopback-multicast.sh)";

struct DaemonSession {
  DaemonSession(const std::string& tag, int port) : ch(tag, port), lcm(ch.url) {}
  /// Saves `m` as the model file, spawns tandemd on it with the channels and `flags`, and waits
  /// for its first target (waiting mode, rest configuration). False if either failed.
  bool start(const recognise::ModelFile& m, const std::vector<std::string>& flags) {
    recognise::save_model(m, model_file.path());
    run.emplace(lcm, col, ch.target, ch.status, ch.belief, ch.preview);
    std::vector<std::string> args = ch.daemon_args(model_file.path());
    args.insert(args.end(), flags.begin(), flags.end());
    return run->spawn(args) && run->wait_first_target(col);
  }
  /// The same with a model file of `b` alone (no task recognizer).
  bool start(const model::Bundle& b, const std::vector<std::string>& flags) { return start({b, nullptr}, flags); }
  const DaemonChannels ch;
  lcm::LCM lcm;
  TempFile model_file{"model.json", ""};
  DaemonCollector col;
  std::optional<DaemonRun> run;
};

inline std::int64_t now_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

inline void publish_pose(lcm::LCM& lcm, const std::string& ch, std::int64_t seq, std::int64_t utime, const double* p,
                         double var) {
  tandem::human_pose_t m;
  m.utime = utime;
  m.seq = seq;
  m.source_id = 0;
  for (int i = 0; i < 3; ++i) m.position[i] = p[i];
  m.orientation[0] = 1;
  m.orientation[1] = m.orientation[2] = m.orientation[3] = 0;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m.position_cov[r][c] = r == c ? var : 0.0;
  lcm.publish(ch, &m);
}

}  // namespace tandem::test
