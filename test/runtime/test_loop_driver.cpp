// tandemd's wake-up path without threads or clocks: poses arrive at simulated times, the
// driver (tandem/runtime/loop_driver.hpp) is woken exactly when the daemon's loop thread
// would be (at each arrival and at next_wake()), and the published targets are checked:
// one per loop period, on the pose's arrival when its period is free, at the period's end
// otherwise, equal to the offline filter for every pose of a tracker no faster than the loop.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "tandem/filter/gp_adf.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "tandem/runtime/loop_driver.hpp"
#include "runtime/loop_fixture.hpp"

using namespace tandem;
using namespace tandem::runtime;

namespace {

constexpr double kT = 0.004;
constexpr double kT0 = 100.0;  // the loop's clock at start (monotonic seconds)

struct Published {
  double t;
  TargetSample target;
};

// Runs the driver over poses (recv_s set, sorted) until t_end, waking it at every arrival and at
// every next_wake(), as Daemon's loop thread does. A pose is in the ring from its recv_s on, or
// from `visible_at[i]` when given (a loop thread woken late, after several arrivals).
std::vector<Published> simulate(LoopDriver& d, const std::vector<PoseSample>& poses, double t_end,
                                const std::vector<double>& visible_at = {}) {
  SpscRing<PoseSample> ring(4096);
  std::vector<Published> pubs;
  d.start(kT0);
  std::size_t i = 0;
  double last = -1.0;
  int same = 0;
  const auto visible = [&](std::size_t k) { return visible_at.empty() ? poses[k].recv_s : visible_at[k]; };
  for (int guard = 0; guard < 10000000; ++guard) {
    const double ta = i < poses.size() ? visible(i) : std::numeric_limits<double>::infinity();
    const double t = std::min(d.next_wake(), ta);
    if (t > t_end) break;
    same = t == last ? same + 1 : 0;
    EXPECT_LT(same, 3) << "the driver asks to be woken again and again at " << t;
    if (same >= 3) break;
    last = t;
    while (i < poses.size() && visible(i) <= t) ring.push(poses[i++]);
    TargetSample out;
    if (d.wake(t, ring, out)) pubs.push_back({t, out});
  }
  return pubs;
}

// Poses at the given arrival times, positions along the fixture's observation path; each is
// time-stamped by its sender when it arrives (utime = recv_s, in µs).
std::vector<PoseSample> poses_at(const std::vector<double>& times, const Eigen::MatrixXd& obs) {
  std::vector<PoseSample> p;
  for (std::size_t k = 0; k < times.size(); ++k) {
    PoseSample s = test::pose_at(obs, static_cast<int>(k % static_cast<std::size_t>(obs.rows())));
    s.seq = static_cast<std::int64_t>(k);
    s.recv_s = times[k];
    s.utime = std::llround(1e6 * times[k]);
    p.push_back(s);
  }
  return p;
}

std::vector<double> stream(double first, double interval, double until) {
  std::vector<double> t;
  for (double a = first; a < until; a += interval) t.push_back(a);
  return t;
}

// Exactly one target in every slot [t0 + kT, t0 + (k+1)T] up to the last one (a slot's
// fallback target is published at its end, i.e. at the next slot's start).
void expect_one_per_slot(const std::vector<Published>& pubs, double t_end) {
  const auto slots = static_cast<std::size_t>(std::floor((t_end - kT0) / kT + 1e-9));
  ASSERT_GE(pubs.size() + 1, slots);
  for (std::size_t j = 0; j + 1 < slots && j < pubs.size(); ++j) {
    const double lo = kT0 + static_cast<double>(j) * kT, hi = lo + kT;
    EXPECT_GE(pubs[j].t, lo - 1e-12) << "target " << j;
    EXPECT_LE(pubs[j].t, hi + 1e-12) << "target " << j;
    EXPECT_EQ(pubs[j].target.seq, static_cast<std::int64_t>(j));
  }
}

// Index into pubs of the first target answering each of T poses (−1: none).
std::vector<int> first_target_of_each_pose(const std::vector<Published>& pubs, int T) {
  std::vector<int> first(static_cast<std::size_t>(T), -1);
  for (std::size_t j = 0; j < pubs.size(); ++j) {
    const auto s = pubs[j].target.pose_seq;
    if (s >= 0 && s < T && first[static_cast<std::size_t>(s)] < 0) first[static_cast<std::size_t>(s)] = static_cast<int>(j);
  }
  return first;
}

// The first target answering each pose of `obs` equals the offline filter of every pose (to
// 1e-12), and the poses in `unanswered` (read in one wake-up with a newer one) have none.
void expect_answers_equal_offline(const std::vector<Published>& pubs, const ControlLoop& loop, const model::Bundle& b,
                                  const Eigen::MatrixXd& obs, const std::vector<int>& unanswered) {
  const int T = static_cast<int>(obs.rows());
  const model::FilteredSequence ref =
      model::filter_sequence(b.tasks[0], obs, 1e-6 * Eigen::MatrixXd::Identity(3, 3),
                             filter::InnovationGate::off());
  const std::vector<int> first = first_target_of_each_pose(pubs, T);
  for (int k = 0; k < T; ++k) {
    if (std::find(unanswered.begin(), unanswered.end(), k) != unanswered.end()) {
      EXPECT_EQ(first[static_cast<std::size_t>(k)], -1) << "pose " << k;
      continue;
    }
    ASSERT_GE(first[static_cast<std::size_t>(k)], 0) << "no target for pose " << k;
    const Published& p = pubs[static_cast<std::size_t>(first[static_cast<std::size_t>(k)])];
    for (int j = 0; j < 7; ++j)
      EXPECT_NEAR(p.target.position[loop.driven_joints()[static_cast<std::size_t>(j)]], ref.mean(k, j), 1e-12)
          << "pose " << k;
  }
}

// The set-up of most tests here: the test model's loop with its validator (with the validator's
// default acceleration limit, or none) and the driver of that loop with the default clock.
constexpr double kNoAccelLimit = std::numeric_limits<double>::infinity();
struct LoopRig {
  LoopRig() : v(test::loop_validator(kT)) {}
  explicit LoopRig(double accel_limit) : v(test::loop_validator(kT, accel_limit)) {}
  const model::Bundle b = test::loop_bundle();
  const validate::Validator v;
  ControlLoop loop{b, 0, v, test::loop_options()};
  LoopDriver d{loop, PublishClockOptions{}};
};

}  // namespace

TEST(LoopDriver, WithoutPosesTargetsGoOutAtEverySlotEnd) {
  LoopRig rig;
  auto& [b, v, loop, d] = rig;
  const auto pubs = simulate(d, {}, kT0 + 0.4);
  ASSERT_EQ(pubs.size(), 100u);
  for (std::size_t j = 0; j < pubs.size(); ++j) {
    EXPECT_NEAR(pubs[j].t, kT0 + static_cast<double>(j + 1) * kT, 1e-9);
    EXPECT_EQ(pubs[j].target.mode, static_cast<int>(Mode::waiting));
  }
}

TEST(LoopDriver, EveryPoseOfASlowerTrackerIsAnsweredOnArrivalAndEqualsTheOfflineFilter) {
  // 100 Hz tracker, 250 Hz loop: each pose's target leaves at its arrival (the same wake-up),
  // equal to model::filter_sequence (`tandem predict`) to 1e-12; the slots between poses get
  // their target at their end.
  LoopRig rig(kNoAccelLimit);
  auto& [b, v, loop, d] = rig;
  const int T = 60;
  const Eigen::MatrixXd obs = test::loop_observations(T);
  const auto poses = poses_at(stream(kT0 + 0.0113, 0.01, kT0 + 0.0113 + 0.01 * T - 1e-9), obs);
  const double t_end = kT0 + 0.64;
  const auto pubs = simulate(d, poses, t_end);
  expect_one_per_slot(pubs, t_end);
  const model::FilteredSequence ref =
      model::filter_sequence(b.tasks[0], obs, 1e-6 * Eigen::MatrixXd::Identity(3, 3),
                             filter::InnovationGate::off());
  const std::vector<int> first = first_target_of_each_pose(pubs, T);
  double worst = 0.0;
  for (int k = 0; k < T; ++k) {
    ASSERT_GE(first[static_cast<std::size_t>(k)], 0) << "no target for pose " << k;
    const Published& p = pubs[static_cast<std::size_t>(first[static_cast<std::size_t>(k)])];
    EXPECT_EQ(p.t, poses[static_cast<std::size_t>(k)].recv_s) << "pose " << k << " waited";
    for (int j = 0; j < 7; ++j) {
      const int i = loop.driven_joints()[static_cast<std::size_t>(j)];
      worst = std::max(worst, std::abs(p.target.position[i] - ref.mean(k, j)));
      EXPECT_NEAR(p.target.position[i], ref.mean(k, j), 1e-12) << "pose " << k;
    }
  }
  EXPECT_EQ(d.counters().superseded, 0);
  EXPECT_EQ(loop.counters().filter_steps, T - 1);
  std::printf("100 Hz tracker: %zu targets, %d poses each answered on arrival (worst |diff| %.1e)\n", pubs.size(),
              T, worst);
}

TEST(LoopDriver, AFasterTrackerGetsASteadyStreamAtItsOwnPhase) {
  // 1 kHz tracker: 4 poses per slot. Each target is published at a pose's arrival (latency 0
  // on this clock), the targets are exactly one period apart, and the poses in between are
  // superseded (not stepped).
  LoopRig rig;
  auto& [b, v, loop, d] = rig;
  const Eigen::MatrixXd obs = test::loop_observations(500);
  const auto poses = poses_at(stream(kT0 + 0.00037, 0.001, kT0 + 0.5), obs);
  const auto pubs = simulate(d, poses, kT0 + 0.5);
  expect_one_per_slot(pubs, kT0 + 0.5);
  int answered = 0;
  for (std::size_t j = 1; j < pubs.size(); ++j) {
    const auto s = pubs[j].target.pose_seq;
    ASSERT_GE(s, 0);
    EXPECT_EQ(pubs[j].t, poses[static_cast<std::size_t>(s)].recv_s) << "target " << j << " not on its pose";
    EXPECT_NEAR(pubs[j].t - pubs[j - 1].t, kT, 1e-9) << "target " << j;
    answered += pubs[j].target.pose_seq != pubs[j - 1].target.pose_seq;
  }
  EXPECT_EQ(answered, static_cast<int>(pubs.size()) - 1);
  const auto stepped = loop.counters().filter_steps + 1;  // + the pose that started the belief
  EXPECT_EQ(stepped + d.counters().superseded + d.waiting(), static_cast<std::int64_t>(poses.size()));
  EXPECT_NEAR(static_cast<double>(stepped), static_cast<double>(pubs.size()), 2.0);
}

TEST(LoopDriver, ATrackerAtTheLoopRateStraddlingTheSlotEdgesLosesNoPose) {
  // 250 Hz tracker whose poses arrive within ±20 µs of the slot edges: two can fall in one
  // slot. The second is published at the next slot's start (it waited < 20 µs), none is lost.
  LoopRig rig;
  auto& [b, v, loop, d] = rig;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> jitter(-20e-6, 20e-6);
  std::vector<double> times;
  for (int k = 1; k < 150; ++k) times.push_back(kT0 + k * kT + jitter(rng));
  const Eigen::MatrixXd obs = test::loop_observations(200);
  const auto poses = poses_at(times, obs);
  const auto pubs = simulate(d, poses, kT0 + 0.6);
  expect_one_per_slot(pubs, kT0 + 0.6);
  std::vector<double> answered(poses.size(), -1.0);
  for (const auto& p : pubs)
    if (p.target.pose_seq >= 0 && answered[static_cast<std::size_t>(p.target.pose_seq)] < 0)
      answered[static_cast<std::size_t>(p.target.pose_seq)] = p.t;
  double worst = 0.0;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    ASSERT_GE(answered[k], 0.0) << "pose " << k << " never answered";
    worst = std::max(worst, answered[k] - poses[k].recv_s);
  }
  EXPECT_LE(worst, 40e-6);
  EXPECT_EQ(d.counters().superseded, 0);
  std::printf("250 Hz tracker at the slot edges: %zu poses answered, worst wait %.1f us\n", poses.size(), 1e6 * worst);
}

TEST(LoopDriver, TickModePublishesAtTheSlotEndsOnly) {
  const model::Bundle b = test::loop_bundle();
  const validate::Validator v = test::loop_validator();
  ControlLoop loop(b, 0, v, test::loop_options());
  PublishClockOptions o;
  o.mode = PublishMode::tick;
  LoopDriver d(loop, o);
  const Eigen::MatrixXd obs = test::loop_observations(100);
  const auto poses = poses_at(stream(kT0 + 0.001, kT, kT0 + 0.2), obs);
  const auto pubs = simulate(d, poses, kT0 + 0.2);
  ASSERT_GE(pubs.size(), 49u);
  for (std::size_t j = 0; j < pubs.size(); ++j) {
    EXPECT_NEAR(pubs[j].t, kT0 + static_cast<double>(j + 1) * kT, 1e-9);
    if (j >= 1) {  // the pose that arrived 1 ms into the slot, answered 3 ms later
      ASSERT_EQ(pubs[j].target.pose_seq, static_cast<std::int64_t>(j));
      EXPECT_NEAR(pubs[j].t - poses[j].recv_s, 0.003, 1e-9);
    }
  }
}

TEST(LoopDriver, ALateWakeUpPublishesOnceAndCountsTheSkippedSlots) {
  LoopRig rig;
  auto& [b, v, loop, d] = rig;
  SpscRing<PoseSample> ring(16);
  TargetSample out;
  d.start(kT0);
  EXPECT_FALSE(d.wake(kT0, ring, out));
  EXPECT_NEAR(d.next_wake(), kT0 + kT, 1e-12);
  // The thread sleeps through 3.5 slots: slot 0's target goes out late, slots 1 and 2 had none.
  EXPECT_TRUE(d.wake(kT0 + 3.5 * kT, ring, out));
  EXPECT_FALSE(d.wake(kT0 + 3.5 * kT, ring, out));  // no burst of catch-up targets
  EXPECT_EQ(d.clock().overruns(), 2);
  EXPECT_NEAR(d.next_wake(), kT0 + 4 * kT, 1e-12);
  // A pose in the current (free) slot is still answered at once.
  const Eigen::MatrixXd obs = test::loop_observations(10);
  PoseSample p = test::pose_at(obs, 0);
  p.recv_s = kT0 + 3.7 * kT;
  ring.push(p);
  EXPECT_TRUE(d.wake(p.recv_s, ring, out));
  EXPECT_EQ(out.pose_seq, 0);
  EXPECT_EQ(d.counters().published, 2);
}

TEST(LoopDriver, AFloodIsOneFilterStepPerTarget) {
  // 10 kHz for 0.2 s: the targets keep their one per slot, each on a pose, one filter step
  // each; every other pose is counted as superseded.
  LoopRig rig;
  auto& [b, v, loop, d] = rig;
  const Eigen::MatrixXd obs = test::loop_observations(1000);
  const auto poses = poses_at(stream(kT0 + 0.00001, 0.0001, kT0 + 0.2), obs);
  const auto pubs = simulate(d, poses, kT0 + 0.2);
  expect_one_per_slot(pubs, kT0 + 0.2);
  const auto stepped = loop.counters().filter_steps + 1;
  EXPECT_LE(stepped, static_cast<std::int64_t>(pubs.size()));
  EXPECT_EQ(stepped + d.counters().superseded + d.waiting(), static_cast<std::int64_t>(poses.size()));
  EXPECT_GT(d.counters().superseded, 0.9 * static_cast<double>(poses.size()));
}

TEST(LoopDriver, TwoPosesOfASlowTrackerInOnePeriodAreBothStepped) {
  // 100 Hz tracker whose poses 20 and 40 arrive late, each together with the next one (a
  // scheduling stall of the sender): the period's target answers the newer pose and the filter
  // stepped both, so every answered target still equals the offline filter of every pose.
  LoopRig rig(kNoAccelLimit);
  auto& [b, v, loop, d] = rig;
  const int T = 60;
  const Eigen::MatrixXd obs = test::loop_observations(T);
  auto times = stream(kT0 + 0.0113, 0.01, kT0 + 0.0113 + 0.01 * T - 1e-9);
  times[20] = times[21];  // drained in one wake-up
  times[40] = times[41];
  const auto poses = poses_at(times, obs);
  const auto pubs = simulate(d, poses, kT0 + 0.64);
  expect_answers_equal_offline(pubs, loop, b, obs, {20, 40});
  EXPECT_EQ(d.counters().superseded, 0);
  EXPECT_EQ(loop.counters().filter_steps, T - 1);
}

TEST(LoopDriver, ASlowTrackersFirstPosesReadInOneBurstAreAllStepped) {
  // A 100 Hz tracker whose first three poses the loop thread drains in one wake-up (it was late:
  // they arrived 10 ms apart but the I/O thread read them back to back, 20 µs apart). The
  // tracker's rate is judged on the poses' own time stamps, so all three are stepped (judged on
  // the arrivals, the 20 µs would make it a flood and the belief would start at the third pose)
  // and every answered target equals the offline filter of every pose.
  LoopRig rig(kNoAccelLimit);
  auto& [b, v, loop, d] = rig;
  const int T = 40;
  const Eigen::MatrixXd obs = test::loop_observations(T);
  auto poses = poses_at(stream(kT0 + 0.0113, 0.01, kT0 + 0.0113 + 0.01 * T - 1e-9), obs);
  std::vector<double> visible(poses.size());
  for (std::size_t k = 0; k < poses.size(); ++k) visible[k] = poses[k].recv_s;
  for (int k = 0; k < 3; ++k) {
    poses[static_cast<std::size_t>(k)].recv_s = poses[2].recv_s + 2e-5 * (k - 2);  // read in a burst
    visible[static_cast<std::size_t>(k)] = poses[2].recv_s;
  }
  const auto pubs = simulate(d, poses, kT0 + 0.44, visible);
  EXPECT_NEAR(d.source_interval(), 0.01, 1e-9);
  expect_answers_equal_offline(pubs, loop, b, obs, {0, 1});
  EXPECT_EQ(d.counters().superseded, 0);
  EXPECT_EQ(loop.counters().filter_steps, T - 1);
}

TEST(ControlLoop, IngestThenEmitLaterStillGivesTheBeliefMeanThenMovesToThePrediction) {
  // A pose stepped at t and its target emitted 3 ms later: the first target after a step is m_k
  // (the offline filter's), the next one is one loop period further along the hold: with the
  // model period equal to the loop period, the prediction m̂_{k+1|k} itself (computed here with
  // a separate workspace).
  const model::Bundle b = test::loop_bundle();
  const validate::Validator v = test::loop_validator(kT, std::numeric_limits<double>::infinity());
  ControlLoop loop(b, 0, v, test::loop_options());
  const Eigen::MatrixXd obs = test::loop_observations(10);
  const model::FilteredSequence ref =
      model::filter_sequence(b.tasks[0], obs.topRows(3), 1e-6 * Eigen::MatrixXd::Identity(3, 3),
                             filter::InnovationGate::off());
  TargetSample out;
  for (int k = 0; k < 3; ++k) {
    const PoseSample p = test::pose_at(obs, k);
    loop.ingest(0.004 * k, &p, 1);
    loop.emit(0.004 * k + 0.003, out);
    for (int j = 0; j < 7; ++j)
      EXPECT_NEAR(out.position[loop.driven_joints()[static_cast<std::size_t>(j)]], ref.mean(k, j), 1e-12)
          << "pose " << k << " mode " << int(out.mode) << " flags " << int(out.limit_flags[0]);
  }
  filter::GpAdfWorkspace ws(*b.tasks[0].filter);
  Eigen::VectorXd mp(7);
  Eigen::MatrixXd Pp(7, 7);
  ASSERT_TRUE(filter::predict(*b.tasks[0].filter, ws, loop.belief_mean(), loop.belief_cov(), mp, Pp).ok());
  loop.prepare();
  loop.emit(0.004 * 3 + 0.003, out);
  for (int j = 0; j < 7; ++j)
    EXPECT_NEAR(out.position[loop.driven_joints()[static_cast<std::size_t>(j)]], mp(j), 1e-12);
}
