// The daemon's real-time loop without I/O: the targets it publishes equal the offline filter
// (`tandem predict`'s code path, model::filter_sequence) step for step; dropouts go to
// predict-only (σ grows) and then to a held target; poses resume tracking; every published
// target is within the URDF limits; a model whose joints are not URDF joints is refused.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "tandem/core/error.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "runtime/loop_fixture.hpp"

using namespace tandem;
using namespace tandem::runtime;


TEST(ControlLoop, PerPoseTargetsEqualTheOfflineFilter) {
  const model::Bundle b = test::loop_bundle();
  const validate::Validator v = test::loop_validator(0.004, std::numeric_limits<double>::infinity());
  ControlLoop loop(b, 0, v, test::loop_options());
  const int T = 60;
  const Eigen::MatrixXd obs = test::loop_observations(T);
  const model::FilteredSequence ref =
      model::filter_sequence(b.tasks[0], obs, 1e-6 * Eigen::MatrixXd::Identity(3, 3),
                             filter::InnovationGate::off());
  TargetSample out, prev;
  for (int k = 0; k < T; ++k) {
    const PoseSample p = test::pose_at(obs, k);
    loop.cycle(0.004 * k, &p, 1, out);
    EXPECT_EQ(out.pose_seq, k);
    EXPECT_EQ(out.mode, static_cast<int>(Mode::tracking));
    for (int j = 0; j < 7; ++j) {
      const int i = loop.driven_joints()[static_cast<std::size_t>(j)];
      // Bit for bit: the loop and `tandem predict` run the same filter::Tracker (issue 16).
      EXPECT_EQ(out.position[i], ref.mean(k, j)) << "step " << k << " joint " << j;
      EXPECT_EQ(out.sigma[i], ref.sd(k, j)) << "step " << k << " joint " << j;
      EXPECT_EQ(out.limit_flags[i], 0);
    }
    for (int i = 7; i < 14; ++i) EXPECT_EQ(out.position[i], v.rest()(i));  // left arm at rest
    test::expect_within_limits(v, out, k > 0 ? &prev : nullptr);
    prev = out;
  }
  EXPECT_EQ(loop.counters().filter_steps, T - 1);
  EXPECT_EQ(loop.counters().filter_failures, 0);
}

// The command smoother (ControlLoopOptions::correction_decay): the targets are the filter's
// posterior means plus the closed-form offset r_k = γ (r_{k−1} + m̂_{k|k−1} − m_k) of the same
// filter run by hand, σ = sqrt(P_ii + r_i²); predict-only steps decay r by γ; the belief itself
// is the unsmoothed filter's; a decay outside [0, 1) is refused.
TEST(ControlLoop, SmoothedCorrectionsAreTheFilterPlusTheClosedFormOffset) {
  const model::Bundle b = test::loop_bundle();
  const validate::Validator v = test::loop_validator(0.004, std::numeric_limits<double>::infinity());
  const filter::GpAdfModel& fm = *b.tasks[0].filter;
  const double g = 0.5;
  ControlLoopOptions o = test::loop_options();
  o.correction_decay = g;
  o.tracking.predict_after_s = 0.02;
  o.tracking.lost_after_s = 10.0;
  ControlLoop loop(b, 0, v, o);
  const int T = 40;
  const Eigen::MatrixXd obs = test::loop_observations(T);
  filter::GpAdfWorkspace ws(fm);
  Eigen::VectorXd m = b.tasks[0].initial_mean, mp(m.size()), r = Eigen::VectorXd::Zero(7), pi(3);
  Eigen::MatrixXd P = b.tasks[0].initial_cov, Pp(P.rows(), P.cols());
  const Eigen::MatrixXd Spi = 1e-6 * Eigen::MatrixXd::Identity(3, 3);
  TargetSample out;
  double worst = 0.0, largest_offset = 0.0;
  const auto expect_target = [&](int k) {
    for (int j = 0; j < 7; ++j) {
      const int i = loop.driven_joints()[static_cast<std::size_t>(j)];
      worst = std::max(worst, std::abs(out.position[i] - (m(j) + r(j))));
      EXPECT_NEAR(out.position[i], m(j) + r(j), 1e-12) << "step " << k << " joint " << j;
      EXPECT_NEAR(out.sigma[i], std::sqrt(P(j, j) + r(j) * r(j)), 1e-12) << "step " << k << " joint " << j;
    }
  };
  double t = 0.0;
  for (int k = 0; k < T; ++k, t += 0.004) {
    const PoseSample p = test::pose_at(obs, k);
    loop.cycle(t, &p, 1, out);
    if (k > 0) {
      ASSERT_TRUE(filter::predict(fm, ws, m, P, mp, Pp).ok());
      pi = obs.row(k).transpose();
      ASSERT_TRUE(filter::update(fm, ws, mp, Pp, pi, Spi, m, P).ok());
      r = g * (r + mp.head(7) - m.head(7));
      largest_offset = std::max(largest_offset, r.norm());
    }
    expect_target(k);
    EXPECT_NEAR((loop.belief_mean() - m).norm(), 0.0, 1e-12) << "the belief is the filter's";
  }
  EXPECT_GT(largest_offset, 1e-4) << "the corrections were too small to test anything";
  // No pose: the first predict-only step comes 0.02 s after the last pose, on a cycle boundary.
  int predicts = 0;
  for (int c = 0; c < 200 && predicts < 3; ++c) {
    t += 0.004;
    const auto before = loop.counters().predict_steps;
    loop.emit(t, out);
    if (loop.counters().predict_steps > before) {
      ASSERT_TRUE(filter::predict(fm, ws, m, P, mp, Pp).ok());
      m = mp;
      P = Pp;
      r *= g;
      ++predicts;
      expect_target(T + predicts);
    }
  }
  EXPECT_EQ(predicts, 3);
  std::printf("smoothed corrections: %d steps, largest offset %.2e, worst |target − closed form| %.1e\n", T - 1,
              largest_offset, worst);
  o.correction_decay = 1.0;
  EXPECT_THROW(ControlLoop(b, 0, v, o), Error);
  o.correction_decay = -0.1;
  EXPECT_THROW(ControlLoop(b, 0, v, o), Error);
}

TEST(ControlLoop, DropoutPredictsThenHoldsThenResumes) {
  const model::Bundle b = test::loop_bundle();
  const validate::Validator v = test::loop_validator();
  ControlLoopOptions o = test::loop_options();
  o.tracking.predict_after_s = 0.02;
  o.tracking.lost_after_s = 0.2;
  ControlLoop loop(b, 0, v, o);
  const Eigen::MatrixXd obs = test::loop_observations(200);
  TargetSample out, prev;
  double t = 0.0;
  int k = 0;
  for (; k < 20; ++k, t += 0.004) {
    const PoseSample p = test::pose_at(obs, k);
    loop.cycle(t, &p, 1, out);
  }
  const double sigma_tracking = out.sigma[0];
  // The person vanishes.
  Mode last = Mode::tracking;
  int predict_cycles = 0, lost_cycles = 0;
  double sigma_max = 0.0;
  for (int c = 0; c < 100; ++c, t += 0.004) {
    prev = out;
    loop.cycle(t, nullptr, 0, out);
    test::expect_within_limits(v, out, &prev);
    const Mode m = static_cast<Mode>(out.mode);
    if (m == Mode::predict_only) {
      ++predict_cycles;
      sigma_max = std::max(sigma_max, out.sigma[0]);
    }
    if (m == Mode::human_lost) ++lost_cycles;
    ASSERT_TRUE(!(last == Mode::human_lost && m == Mode::predict_only)) << "modes only move forwards";
    last = m;
  }
  EXPECT_NEAR(predict_cycles, (0.2 - 0.02) / 0.004, 2);
  EXPECT_GT(lost_cycles, 40);
  EXPECT_GT(sigma_max, sigma_tracking);  // predict-only: the belief widens
  EXPECT_GT(loop.counters().predict_steps, 0);
  // Held: the target no longer moves once the hold has ramped down.
  prev = out;
  loop.cycle(t, nullptr, 0, out);
  t += 0.004;
  for (int i = 0; i < 14; ++i) EXPECT_EQ(out.position[i], prev.position[i]);
  EXPECT_EQ(out.mode, static_cast<int>(Mode::human_lost));
  // The person returns: tracking at once.
  const PoseSample p = test::pose_at(obs, k);
  loop.cycle(t, &p, 1, out);
  EXPECT_EQ(out.mode, static_cast<int>(Mode::tracking));
  EXPECT_EQ(out.pose_seq, k);
}

// The split step as tandemd runs it (prepare() after every target: the prediction through f is
// made before the next pose, which then costs only the update through h): through tracking,
// predict-only, human lost, resumption, reset() and a restart, the loop's belief is bit for bit
// that of filter::step and filter::predict applied on the spot in the same order (the reference
// follows the loop's counters), with one and two filter threads; every step after the first
// had its prediction ready. Without prepare() the same beliefs, no step prepared.
TEST(ControlLoop, SplitStepBeliefIsTheFilterStepBitForBit) {
  const model::Bundle b = test::loop_bundle();
  const validate::Validator v = test::loop_validator();
  const filter::GpAdfModel& fm = *b.tasks[0].filter;
  const Eigen::MatrixXd obs = test::loop_observations(120);
  for (const int threads : {1, 2})
    for (const bool prepare : {true, false}) {
      SCOPED_TRACE("threads " + std::to_string(threads) + (prepare ? " prepared" : " on the spot"));
      ControlLoopOptions o = test::loop_options();
      o.filter_threads = threads;
      o.tracking.predict_after_s = 0.02;
      o.tracking.lost_after_s = 0.1;
      ControlLoop loop(b, 0, v, o);
      filter::GpAdfWorkspace ws(fm);
      Eigen::VectorXd m = b.tasks[0].initial_mean, pi(3);
      Eigen::MatrixXd P = b.tasks[0].initial_cov, Spi(3, 3);
      LoopCounters seen;
      bool started = false;
      TargetSample out;
      int mismatches = 0, steps = 0, predicts = 0;
      double t = 0.0;
      for (int c = 0; c < 400; ++c, t += 0.004) {
        if (c == 300) {  // forget the person: back to the prior on the next pose
          loop.reset();
          started = false;
          m = b.tasks[0].initial_mean;
          P = b.tasks[0].initial_cov;
        }
        // Poses in cycles 0–59, a gap (predict-only, then lost), poses again from 150 on.
        const bool send = c < 60 || c >= 150;
        const PoseSample p = test::pose_at(obs, c % 120);
        loop.cycle(t, &p, send ? 1 : 0, out);
        if (prepare) loop.prepare();
        // The reference, in the loop's order: the pose's step (ingest), then predict-only steps (emit).
        const LoopCounters& now = loop.counters();
        if (send && !started) {
          started = true;  // the first pose starts the belief at the prior
        } else if (now.filter_steps > seen.filter_steps) {
          for (int i = 0; i < 3; ++i) pi(i) = p.position[i];
          for (int r = 0; r < 3; ++r)
            for (int q = 0; q < 3; ++q) Spi(r, q) = p.cov[3 * r + q];
          ASSERT_TRUE(filter::step(fm, ws, m, P, pi, Spi).ok());
          ++steps;
        }
        for (auto k = seen.predict_steps; k < now.predict_steps; ++k, ++predicts)
          ASSERT_TRUE(filter::predict(fm, ws, m, P, m, P).ok());
        seen = now;
        mismatches += !(loop.belief_mean() == m && loop.belief_cov() == P);
      }
      EXPECT_EQ(mismatches, 0);
      EXPECT_EQ(loop.counters().filter_steps, steps);
      EXPECT_GT(steps, 300);
      EXPECT_GT(predicts, 2);
      EXPECT_EQ(loop.counters().filter_failures, 0);
      // Prepared: every step (the first pose of a person sets the prior without a step, and
      // prepare() predicts from it; human lost leaves the belief and its prediction alone).
      EXPECT_EQ(loop.counters().prepared_steps, prepare ? steps : 0);
    }
}

TEST(ControlLoop, TimerClockStepsOncePerModelPeriodAndInterpolates) {
  // Model period 20 ms, loop 4 ms: one filter step per 5 cycles, and between steps the target
  // moves towards the one-step prediction instead of jumping every 20 ms.
  const model::Bundle b = test::loop_bundle(0.02);
  const validate::Validator v = test::loop_validator();
  ControlLoopOptions o = test::loop_options();
  o.clock = StepClock::timer;
  ControlLoop loop(b, 0, v, o);
  const Eigen::MatrixXd obs = test::loop_observations(300);
  TargetSample out, prev;
  int moving = 0;
  for (int c = 0; c < 250; ++c) {
    const PoseSample p = test::pose_at(obs, c);
    prev = out;
    loop.cycle(0.004 * c, &p, 1, out);
    if (c > 5) moving += std::abs(out.position[0] - prev.position[0]) > 1e-9;
    if (c > 0) test::expect_within_limits(v, out, &prev);
  }
  EXPECT_NEAR(loop.counters().filter_steps, 250 / 5, 2);
  EXPECT_GT(loop.counters().superseded_poses, 150);
  // A staircase would move the target in one cycle of five; the first-order hold moves it in
  // (nearly) every cycle.
  EXPECT_GT(moving, 0.9 * (250 - 6));
}

TEST(ControlLoop, RefusesModelsTheUrdfDoesNotDescribe) {
  model::Bundle b = test::loop_bundle();
  const validate::Validator v = test::loop_validator();
  b.robot_dofs[3] = "elbow";  // not a YuMi joint
  EXPECT_THROW(ControlLoop(b, 0, v, test::loop_options()), Error);
  b = test::loop_bundle();
  EXPECT_THROW(ControlLoop(b, 1, v, test::loop_options()), Error);  // no such task
  ControlLoopOptions o = test::loop_options();
  o.loop_period_s = 0.002;  // not the validator's period
  EXPECT_THROW(ControlLoop(b, 0, v, o), Error);
}

TEST(ControlLoop, RandomModelsAndPosesNeverPublishATargetOutsideTheLimits) {
  // Models whose f and h are random GPs (outputs of any size, including far outside the joint
  // ranges), poses from tame to absurd: whatever the filter says, the published target is
  // finite, inside the URDF's position limits and within v_max·T of the previous one.
  const validate::Validator v = test::loop_validator();
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int flagged = 0;
  for (int c = 0; c < 100; ++c) {
    model::Bundle b = test::loop_bundle(0.004, 20, 1000 + c);
    const auto& t0 = *b.tasks[0].filter;
    const double scale = std::pow(10.0, 3.0 * u(rng));  // increments from 1e-3 to 1e3 rad
    Eigen::MatrixXd dX = scale * tandem::test::randn(t0.f().n(), 7, rng);
    Eigen::MatrixXd H = 10.0 * tandem::test::randn(t0.h().n(), 3, rng);
    b.tasks[0].filter = std::make_shared<const filter::GpAdfModel>(
        test::loop_gp(t0.f().inputs(), dX, 0.05 + std::abs(u(rng)), scale, 1e-3 * scale),
        test::loop_gp(t0.h().inputs(), H, 0.05 + std::abs(u(rng)), 10.0, 0.01));
    ControlLoop loop(b, 0, v, test::loop_options());
    TargetSample out, prev;
    for (int k = 0; k < 50; ++k) {
      PoseSample p;
      p.seq = k;
      const double mag = k % 10 == 9 ? 1e6 : 1.0;
      for (int i = 0; i < 3; ++i) p.position[i] = mag * u(rng);
      for (int i = 0; i < 3; ++i) p.cov[4 * i] = std::pow(10.0, -6.0 + 6.0 * std::abs(u(rng)));
      loop.cycle(0.004 * k, &p, 1, out);
      test::expect_within_limits(v, out, k > 0 ? &prev : nullptr);
      for (int i = 0; i < kYumiJoints; ++i) flagged += out.limit_flags[i] != 0;
      prev = out;
    }
  }
  std::printf("random models: %d joint-cycles with a limit flag, none published outside the limits\n", flagged);
  EXPECT_GT(flagged, 0);  // the models did try to leave the limits
}

TEST(ControlLoop, APoseFloodIsCappedPerCycle) {
  const model::Bundle b = test::loop_bundle();
  const validate::Validator v = test::loop_validator();
  ControlLoop loop(b, 0, v, test::loop_options());
  const Eigen::MatrixXd obs = test::loop_observations(1000);
  std::vector<PoseSample> burst;
  for (int k = 0; k < 1000; ++k) burst.push_back(test::pose_at(obs, k));
  TargetSample out;
  loop.cycle(0.0, burst.data(), 1, out);  // starts the belief
  loop.cycle(0.004, burst.data() + 1, 999, out);
  // 40 poses per cycle at 10 kHz; 999 at once here: at most 4 steps, the newest pose used.
  EXPECT_EQ(loop.counters().filter_steps, 4);
  EXPECT_EQ(loop.counters().superseded_poses, 995);
  EXPECT_EQ(out.pose_seq, 999);
}
