// One commander per target channel, end to end over real LCM (docs/daemon.md "One commander per
// channel"): a second tandemd started on the channels of a running one listens first, sees the
// first one's targets and never publishes a target (its status says "yielded"); two started at
// the same moment settle on the older one within 100 ms of the first target. Skips when this
// machine cannot do multicast on loopback.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <chrono>
#include <map>
#include <thread>

#include "runtime/loop_fixture.hpp"
#include "transport/daemon_fixture.hpp"

extern char** environ;

using namespace tandem;
using namespace std::chrono_literals;

namespace {

// A tandemd process of its own (the session's collector is on the channels already).
struct Extra {
  pid_t pid = 0;
  bool spawn(std::vector<std::string> args) {
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    return posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), environ) == 0;
  }
  ~Extra() {
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
  }
  void stop() {
    if (pid > 0) {
      ::kill(pid, SIGTERM);
      ::waitpid(pid, nullptr, 0);
      pid = 0;
    }
  }
};

const std::vector<std::string> kFlags = {"--rate-hz", "250", "--status-rate-hz", "20", "--realtime", "false",
                                         "--run-for-s", "20"};

}  // namespace

TEST(DaemonCommanders, ASecondDaemonOnTheSameChannelsNeverCommands) {
  test::DaemonSession d("CMD", 7694);
  if (!d.lcm.good()) GTEST_SKIP() << test::kNoMulticast;
  const model::Bundle b = test::loop_bundle();
  ASSERT_TRUE(d.start(b, kFlags)) << "tandemd published nothing";
  std::this_thread::sleep_for(100ms);
  Extra second;
  std::vector<std::string> args = d.ch.daemon_args(d.model_file.path());
  args.insert(args.end(), kFlags.begin(), kFlags.end());
  ASSERT_TRUE(second.spawn(args));
  std::this_thread::sleep_for(800ms);
  second.stop();
  d.run->stop();

  std::lock_guard<std::mutex> l(d.col.mu);
  std::map<std::int64_t, int> ids;
  for (const auto& t : d.col.targets) ++ids[t.commander_id];
  ASSERT_EQ(ids.size(), 1u) << "targets of more than one commander on the channel";
  const std::int64_t first = ids.begin()->first;
  EXPECT_GT(first, 0);
  bool second_yielded = false, first_saw_it = false;
  for (const auto& s : d.col.status) {
    if (s.commander_id != first && s.state == 6) {
      second_yielded = true;
      EXPECT_GT(s.foreign_targets, 0);
      EXPECT_GT(s.targets_withheld, 0);
      EXPECT_NE(s.state_name.find("yielded"), std::string::npos) << s.state_name;
    }
    if (s.commander_id == first) {
      EXPECT_NE(s.state, 6) << "the commanding daemon must not yield to a newer one";
      first_saw_it = first_saw_it || s.foreign_targets > 0;
    }
  }
  EXPECT_TRUE(second_yielded) << "no status of the second daemon saying it yielded";
  EXPECT_FALSE(first_saw_it) << "the second daemon published a target";
}

TEST(DaemonCommanders, TwoStartedTogetherSettleOnOneWithin100ms) {
  test::DaemonSession d("CMD2", 7695);
  if (!d.lcm.good()) GTEST_SKIP() << test::kNoMulticast;
  const model::Bundle b = test::loop_bundle();
  recognise::save_model({b, nullptr}, d.model_file.path());
  d.run.emplace(d.lcm, d.col, d.ch.target, d.ch.status, d.ch.belief);
  Extra a, c;
  std::vector<std::string> args = d.ch.daemon_args(d.model_file.path());
  args.insert(args.end(), kFlags.begin(), kFlags.end());
  ASSERT_TRUE(a.spawn(args));
  ASSERT_TRUE(c.spawn(args));
  std::this_thread::sleep_for(1500ms);
  a.stop();
  c.stop();
  d.run->stop();

  std::lock_guard<std::mutex> l(d.col.mu);
  ASSERT_FALSE(d.col.targets.empty()) << "neither daemon commanded";
  const auto t0 = d.col.target_arrivals.front();
  std::map<std::int64_t, int> late;
  for (std::size_t i = 0; i < d.col.targets.size(); ++i)
    if (d.col.target_arrivals[i] - t0 > 100ms) ++late[d.col.targets[i].commander_id];
  ASSERT_EQ(late.size(), 1u) << "more than one commander 100 ms after the first target";
  // The one left is the older (smaller id): the other yielded to it.
  for (const auto& t : d.col.targets) EXPECT_GE(t.commander_id, late.begin()->first);
}
