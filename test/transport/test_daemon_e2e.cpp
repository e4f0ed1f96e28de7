// tandemd end to end over real LCM (udpm on loopback, TTL 0): the daemon process is started on
// a model file, a replayed human is sent as pose messages, and the targets it publishes are
// compared with the offline filter (`tandem predict`'s code path) for the same inputs: equal to
// 1e-12, in order, none missing. Then faults are injected on the pose channel (garbage bytes,
// another type's fingerprint, NaN, a non-PSD covariance, a stale, a future-dated and an
// out-of-order pose) and the status counters must match; the person then vanishes and the
// targets go predict-only, then hold. Every target received is finite and inside the URDF
// limits. Skips (with the reason) when this machine cannot do multicast on loopback.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <map>
#include <chrono>
#include <cmath>
#include <lcm/lcm-cpp.hpp>
#include <mutex>
#include <set>
#include <tandem/daemon_status_t.hpp>
#include <tandem/human_pose_t.hpp>
#include <tandem/joint_target_t.hpp>
#include <thread>
#include <vector>

#include "tandem/io/message_decode.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "tandem/transport/pose_replay.hpp"
#include "transport/daemon_fixture.hpp"
#include "runtime/loop_fixture.hpp"

extern char** environ;

using namespace tandem;
using namespace std::chrono_literals;

namespace {

using test::now_us;
using test::publish_pose;

}  // namespace

TEST(DaemonEndToEnd, TargetsEqualTheOfflineFilterFaultsAreCountedDropoutHolds) {
  test::DaemonSession d("E2E", 7691);
  if (!d.lcm.good()) GTEST_SKIP() << test::kNoMulticast;
  const model::Bundle b = test::loop_bundle();
  ASSERT_TRUE(d.start(b, {"--rate-hz", "250", "--status-rate-hz", "50", "--accel-limit", "1e9", "--predict-after-s",
                          "0.3", "--lost-after-s", "0.7", "--max-pose-age-s", "0.5", "--max-future-s", "0.5",
                          "--realtime", "false", "--run-for-s", "20", "--gate-false-alarm", "0"}))
      << "tandemd published nothing";

  // 1. A replayed human: 80 poses at 100 Hz, σ = 1 mm.
  const int T = 80;
  const Eigen::MatrixXd obs = test::loop_observations(T);
  transport::ReplayOptions ro;
  ro.lcm_url = d.ch.url;
  ro.channel = d.ch.pose;
  ro.period = 0.01;
  ro.sigma = 1e-3;
  const transport::ReplayReport rep = transport::replay_poses(obs, ro);
  EXPECT_EQ(rep.sent, T);
  std::this_thread::sleep_for(50ms);

  // 2. Faults on the pose channel, each of a known kind.
  const double p[3] = {0.4, -0.2, 0.3}, nanp[3] = {0.4, std::nan(""), 0.3};
  const std::uint8_t garbage[5] = {1, 2, 3, 4, 5};
  d.lcm.publish(d.ch.pose, garbage, sizeof garbage);                    // undecodable
  tandem::joint_target_t other{};
  d.lcm.publish(d.ch.pose, &other);                                     // wrong fingerprint
  publish_pose(d.lcm, d.ch.pose, 1000, now_us(), nanp, 1e-6);           // non-finite
  publish_pose(d.lcm, d.ch.pose, 1001, now_us(), p, -1e-6);             // covariance not PSD
  publish_pose(d.lcm, d.ch.pose, 1002, now_us() - 2000000, p, 1e-6);    // stale (2 s old)
  publish_pose(d.lcm, d.ch.pose, 1003, now_us() + 2000000, p, 1e-6);    // future-dated
  publish_pose(d.lcm, d.ch.pose, 5, now_us(), p, 1e-6);                 // out of order (seq 5 < 79)
  // 3. The person vanishes: predict-only after 0.3 s, hold after 0.7 s. (The gaps are wide
  // enough that a loaded machine's scheduling stall of the replay, tens of ms, does not make
  // the daemon predict between two poses of the stream; that would be a real divergence from
  // the offline filter, reported below as such.)
  std::this_thread::sleep_for(1300ms);
  const int wstatus = d.run->stop();
  EXPECT_TRUE(WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) << "tandemd exit status " << wstatus;

  std::lock_guard<std::mutex> l(d.col.mu);
  // The offline reference for exactly the poses sent.
  const model::FilteredSequence ref =
      model::filter_sequence(b.tasks[0], obs, ro.sigma * ro.sigma * Eigen::MatrixXd::Identity(3, 3),
                             filter::InnovationGate::off());  // the fixture is not calibrated (loop_fixture.hpp)
  const validate::Validator v = test::loop_validator();
  const std::vector<int> idx = v.check_joint_names(b.robot_dofs);
  std::vector<int> first(T, -1);
  std::int64_t last_seq = -1, last_pose_seq = -1;
  int predict_only = 0, held = 0;
  double worst = 0.0;
  for (std::size_t i = 0; i < d.col.targets.size(); ++i) {
    const auto& t = d.col.targets[i];
    ASSERT_GT(t.seq, last_seq) << "targets out of order";
    last_seq = t.seq;
    ASSERT_GE(t.pose_seq, last_pose_seq);
    last_pose_seq = t.pose_seq;
    ASSERT_TRUE(t.valid);
    for (int j = 0; j < 14; ++j) {
      ASSERT_TRUE(std::isfinite(t.position[j]) && std::isfinite(t.velocity[j]) && std::isfinite(t.sigma[j]));
      ASSERT_GE(t.position[j], v.lower()(j));
      ASSERT_LE(t.position[j], v.upper()(j));
      ASSERT_LE(std::abs(t.velocity[j]), v.max_velocity()(j) * (1 + 1e-9));
    }
    if (t.pose_seq >= 0 && t.pose_seq < T && first[static_cast<std::size_t>(t.pose_seq)] < 0)
      first[static_cast<std::size_t>(t.pose_seq)] = static_cast<int>(i);
    if (t.mode == 2 && t.pose_seq >= 0 && t.pose_seq < T - 1)
      ADD_FAILURE() << "predict-only target after pose " << t.pose_seq
                    << " of the stream: a gap over --predict-after-s between two replayed poses";
    predict_only += t.mode == 2;
    held += t.mode == 3;
  }
  // Every pose gets its own target, except when scheduling jitter puts two poses of this
  // 100 Hz stream into one 4 ms period: both are stepped and the period's target answers the
  // newer (LoopDriver). The filter lost nothing as long as every answered target equals the
  // offline filter that stepped every pose.
  int unanswered = 0;
  for (int k = 0; k < T; ++k) {
    if (first[static_cast<std::size_t>(k)] < 0) {
      ++unanswered;
      ASSERT_LT(k, T - 1) << "no target for the last pose";
      continue;
    }
    const auto& t = d.col.targets[static_cast<std::size_t>(first[static_cast<std::size_t>(k)])];
    for (int j = 0; j < 7; ++j) {
      worst = std::max(worst, std::abs(t.position[idx[static_cast<std::size_t>(j)]] - ref.mean(k, j)));
      // Bit for bit: tandemd's target over LCM is `tandem predict`'s mean (one filter::Tracker).
      EXPECT_EQ(t.position[idx[static_cast<std::size_t>(j)]], ref.mean(k, j)) << "pose " << k;
    }
  }
  std::printf("tandemd e2e: %zu targets, %d poses matched (worst |diff| %.2e), %d answered by a later "
              "pose's target, %d predict-only, %d held\n",
              d.col.targets.size(), T - unanswered, worst, unanswered, predict_only, held);
  EXPECT_LE(unanswered, T / 10);
  EXPECT_GT(predict_only, 0);
  EXPECT_GT(held, 0);

  ASSERT_FALSE(d.col.status.empty());
  const auto& s = d.col.status.back();
  EXPECT_EQ(s.poses_received, T + 7);
  EXPECT_EQ(s.poses_accepted, T);
  EXPECT_EQ(s.rejected_undecodable, 1);
  EXPECT_EQ(s.rejected_fingerprint, 1);
  EXPECT_EQ(s.rejected_nonfinite, 1);
  EXPECT_EQ(s.rejected_covariance, 1);
  EXPECT_EQ(s.rejected_stale, 1);
  EXPECT_EQ(s.rejected_future, 1);
  EXPECT_EQ(s.rejected_out_of_order, 1);
  EXPECT_EQ(s.filter_failures, 0);
  EXPECT_EQ(s.poses_dropped, 0);
  // A superseded pose was not stepped, so the targets after it cannot equal the offline filter:
  // the loop thread was late by more than LoopDriver::kMaxStepsWhenSlow poses of the stream.
  EXPECT_EQ(s.poses_superseded, 0) << "tandemd's loop thread stalled for over 40 ms";
}

TEST(DaemonEndToEnd, APoseFloodOverLcmDoesNotStallTheLoop) {
  // ~10 kHz of valid poses for 1.5 s on the pose channel of a real tandemd: the targets keep
  // coming at the loop rate (one per 4 ms period), each steps at most one pose, and the status
  // counts the rest as superseded (or dropped, if the hand-off ring overflowed).
  test::DaemonSession d("FLOOD", 7692);
  if (!d.lcm.good()) GTEST_SKIP() << test::kNoMulticast;
  ASSERT_TRUE(d.start(test::loop_bundle(), {"--status-rate-hz", "50", "--realtime", "false", "--run-for-s", "20",
                                            "--max-pose-age-s", "0.5", "--max-future-s", "0.5"}))
      << "tandemd published nothing";

  // The flood: 15 000 poses, one every 100 µs (as fast as this machine manages).
  const int N = 15000;
  const Eigen::MatrixXd obs = test::loop_observations(200);
  std::size_t before = 0;
  {
    std::lock_guard<std::mutex> l(d.col.mu);
    before = d.col.targets.size();
  }
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < N; ++k) {
    std::this_thread::sleep_until(t0 + std::chrono::microseconds(100 * k));
    const double p[3] = {obs(k % 200, 0), obs(k % 200, 1), obs(k % 200, 2)};
    publish_pose(d.lcm, d.ch.pose, k, now_us(), p, 1e-6);
  }
  const auto t1 = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(300ms);
  const int wstatus = d.run->stop();
  EXPECT_TRUE(WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) << "tandemd exit status " << wstatus;

  std::lock_guard<std::mutex> l(d.col.mu);
  const double flood_s = std::chrono::duration<double>(t1 - t0).count();
  // Targets received while the flood ran, and the longest silence between two of them.
  int during = 0;
  double worst_gap_ms = 0.0;
  for (std::size_t i = before; i < d.col.target_arrivals.size(); ++i) {
    if (d.col.target_arrivals[i] >= t0 && d.col.target_arrivals[i] <= t1) ++during;
    if (i > before && d.col.target_arrivals[i - 1] >= t0 && d.col.target_arrivals[i] <= t1)
      worst_gap_ms = std::max(worst_gap_ms, std::chrono::duration<double, std::milli>(d.col.target_arrivals[i] - d.col.target_arrivals[i - 1]).count());
  }
  std::set<std::int64_t> answered;
  std::int64_t last_seq = -1;
  for (const auto& t : d.col.targets) {
    ASSERT_GT(t.seq, last_seq);
    last_seq = t.seq;
    for (int j = 0; j < 14; ++j) ASSERT_TRUE(std::isfinite(t.position[j]));
    if (t.pose_seq >= 0) answered.insert(t.pose_seq);
  }
  ASSERT_FALSE(d.col.status.empty());
  const auto& s = d.col.status.back();
  const std::int64_t used = s.poses_accepted - s.poses_superseded - s.poses_dropped;
  std::printf("flood: %d poses in %.2f s (%.0f Hz); %lld received, %lld accepted, %lld superseded, %lld dropped; "
              "%d targets during the flood (%.0f Hz), longest gap %.1f ms; %zu poses answered\n",
              N, flood_s, N / flood_s, static_cast<long long>(s.poses_received),
              static_cast<long long>(s.poses_accepted), static_cast<long long>(s.poses_superseded),
              static_cast<long long>(s.poses_dropped), during, during / flood_s, worst_gap_ms, answered.size());
  // The loop kept its rate: at least half the nominal 250 Hz (loose: a loaded test machine).
  EXPECT_GE(during, static_cast<int>(0.5 * 250.0 * flood_s));
  EXPECT_LE(worst_gap_ms, 100.0);
  // Every accepted pose is accounted for: stepped for a target (at most one per target), or
  // superseded, or dropped.
  EXPECT_EQ(s.poses_received, s.poses_accepted + s.rejected_undecodable + s.rejected_fingerprint +
                                  s.rejected_nonfinite + s.rejected_covariance + s.rejected_stale +
                                  s.rejected_future + s.rejected_out_of_order + s.rejected_quaternion);
  EXPECT_GE(s.poses_accepted, N / 2);  // UDP on loopback may lose some; most arrive
  EXPECT_GE(used, static_cast<std::int64_t>(answered.size()));
  EXPECT_LE(used, s.targets_published);
  EXPECT_GT(s.poses_superseded + s.poses_dropped, s.poses_accepted * 8 / 10);
  EXPECT_EQ(s.filter_failures, 0);
}

// tandemd --preview-points over real LCM: previews come at their rate while the person is
// tracked, each with K points one loop period apart, finite, inside the URDF limits and within
// a period's velocity of the point before (starting from the target it continues, which was
// published), σ 0 on the joints the model does not drive; and the first point is the target the
// daemon published next when no pose came in between (the hold towards the model's prediction).
TEST(DaemonEndToEnd, PreviewOnLcmIsValidatedAndContinuesTheTargets) {
  test::DaemonSession d("PREVIEW", 7697);
  if (!d.lcm.good()) GTEST_SKIP() << test::kNoMulticast;
  const model::Bundle b = test::loop_bundle(0.012);  // 3 loop periods per model step
  const int K = 50;
  ASSERT_TRUE(d.start(b, {"--rate-hz", "250", "--status-rate-hz", "20", "--predict-after-s", "0.3", "--lost-after-s",
                          "0.7", "--realtime", "false", "--run-for-s", "20", "--gate-false-alarm", "0",
                          "--preview-points", std::to_string(K), "--preview-rate-hz", "20"}))
      << "tandemd published nothing";
  const int T = 80;
  transport::ReplayOptions ro;
  ro.lcm_url = d.ch.url;
  ro.channel = d.ch.pose;
  ro.period = 0.01;
  ro.sigma = 1e-3;
  const transport::ReplayReport rep = transport::replay_poses(test::loop_observations(T), ro);
  EXPECT_EQ(rep.sent, T);
  std::this_thread::sleep_for(500ms);  // into predict-only
  const int wstatus = d.run->stop();
  EXPECT_TRUE(WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) << "tandemd exit status " << wstatus;

  std::lock_guard<std::mutex> l(d.col.mu);
  const validate::Validator v = test::loop_validator();
  const std::vector<int> idx = v.check_joint_names(b.robot_dofs);
  std::map<std::int64_t, const tandem::joint_target_t*> by_seq;
  std::map<std::int64_t, std::int64_t> first_of_pose;  // pose seq → seq of its first target
  for (const auto& t : d.col.targets) {
    by_seq[t.seq] = &t;
    if (!first_of_pose.count(t.pose_seq)) first_of_pose[t.pose_seq] = t.seq;
  }
  // 0.8 s of poses and 0.3 s before predict-only at 20 Hz: about 20 previews.
  EXPECT_GE(d.col.previews.size(), 12u);
  int continued = 0, compared = 0;
  std::int64_t last_seq = -1;
  for (const auto& p : d.col.previews) {
    ASSERT_EQ(p.points, K);
    ASSERT_EQ(p.position.size(), static_cast<std::size_t>(K));
    EXPECT_EQ(p.period_s, 0.004);
    EXPECT_EQ(p.task_id, 0);
    EXPECT_TRUE(p.mode == 1 || p.mode == 2);
    EXPECT_GT(p.seq, last_seq);
    last_seq = p.seq;
    const auto origin = by_seq.find(p.target_seq);
    ASSERT_NE(origin, by_seq.end()) << "the preview continues a target that was not published";
    EXPECT_EQ(p.commander_id, origin->second->commander_id);
    const double* prev = origin->second->position;
    for (int j = 0; j < K; ++j) {
      const auto js = static_cast<std::size_t>(j);
      for (int i = 0; i < 14; ++i) {
        const auto is = static_cast<std::size_t>(i);
        ASSERT_TRUE(std::isfinite(p.position[js][is]) && std::isfinite(p.sigma[js][is]));
        ASSERT_GE(p.position[js][is], v.lower()(i));
        ASSERT_LE(p.position[js][is], v.upper()(i));
        ASSERT_LE(std::abs(p.position[js][is] - prev[i]), v.max_velocity()(i) * 0.004 * (1 + 1e-9));
        ASSERT_GE(p.sigma[js][is], 0.0);
        if (std::find(idx.begin(), idx.end(), i) == idx.end()) {
          ASSERT_EQ(p.sigma[js][is], 0.0);
        }
      }
      prev = p.position[js].data();
    }
    ++continued;
    // The next published target, when no pose came in between and it is still within the model
    // period of the pose's step (its hold α = n/3 ≤ 1, n targets after the pose's first), is the
    // first point; later the daemon's hold stays at the one-step prediction, the preview goes on.
    const auto next = by_seq.find(p.target_seq + 1);
    const std::int64_t n = next == by_seq.end() ? 99 : next->second->seq - first_of_pose[origin->second->pose_seq];
    if (next != by_seq.end() && next->second->pose_seq == origin->second->pose_seq && next->second->mode == 1 && n <= 3) {
      for (int i = 0; i < 14; ++i) EXPECT_NEAR(p.position[0][static_cast<std::size_t>(i)], next->second->position[i], 1e-9);
      ++compared;
    }
  }
  std::printf("tandemd preview e2e: %zu previews of %d points, %d continue a published target, %d compared with the "
              "next target\n",
              d.col.previews.size(), K, continued, compared);
  EXPECT_GT(compared, 0);
}
