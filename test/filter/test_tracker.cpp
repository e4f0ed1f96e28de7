// filter::Tracker, the one belief holder, against the free functions it is built on
// (filter::predict / filter::step, run by hand here): bit for bit for updates, look-ahead and
// dropouts in any order, unchanged state on stale, non-finite and wrong-size input, and the
// first-order hold; filter::CorrectionSmoother against its closed form.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tandem/core/error.hpp"
#include "tandem/core/flush_denormals.hpp"
#include "tandem/filter/correction_smoother.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/filter/tracker.hpp"
#include "filter/tracker_fixture.hpp"

using namespace tandem;
using test::TrackerFixture;

TEST_F(TrackerFixture, UpdatesAreFilterStepBitForBit) {
  filter::Tracker tr(model, 1, filter::InnovationGate::off());
  tr.reset(task.initial_mean, task.initial_cov);
  filter::GpAdfWorkspace ws(model);
  Eigen::VectorXd m = task.initial_mean;
  Eigen::MatrixXd P = task.initial_cov;
  for (int k = 1; k < obs.rows(); ++k) {
    const Eigen::VectorXd pi = obs.row(k).transpose();
    if (k % 3 == 0) tr.prepare();  // prepared ahead or not: the same step
    const filter::StepResult a = tr.update(pi, Spi);
    const filter::StepResult b = filter::step(model, ws, m, P, pi, Spi);
    ASSERT_TRUE(a.ok() && b.ok()) << k;
    EXPECT_EQ(tr.step(), k);
    EXPECT_FALSE(tr.predicted());
    ASSERT_TRUE(test::same_bits(tr.mean(), m)) << "step " << k;
    ASSERT_TRUE(test::same_bits(tr.cov(), P)) << "step " << k;
    EXPECT_EQ(a.log_likelihood, b.log_likelihood);
    EXPECT_EQ(a.out_of_support, b.out_of_support);
    EXPECT_TRUE(test::same_bits(tr.workspace().mh, ws.mh));
  }
}

TEST_F(TrackerFixture, DropoutsAndLookAheadAreFilterPredictThenStep) {
  // Observations at steps 2, 3, 7 and 8; a command looks ahead to 7 before its observation.
  filter::Tracker tr(model, 1, filter::InnovationGate::off());
  tr.reset(task.initial_mean, task.initial_cov);
  Eigen::VectorXd mean(7), sd(7);
  filter::GpAdfWorkspace ws(model);
  Eigen::VectorXd m = task.initial_mean;
  Eigen::MatrixXd P = task.initial_cov;
  auto predict_by_hand = [&] { ASSERT_TRUE(filter::predict(model, ws, m, P, m, P).ok()); };
  auto step_by_hand = [&](int k) {
    ASSERT_TRUE(filter::step(model, ws, m, P, obs.row(k).transpose(), Spi).ok());
  };

  ASSERT_TRUE(tr.observe(2, obs.row(2).transpose(), Spi).ok());
  predict_by_hand();
  step_by_hand(2);
  EXPECT_TRUE(test::same_bits(tr.mean(), m) && test::same_bits(tr.cov(), P));
  ASSERT_TRUE(tr.observe(3, obs.row(3).transpose(), Spi).ok());
  step_by_hand(3);
  EXPECT_TRUE(test::same_bits(tr.mean(), m) && test::same_bits(tr.cov(), P));

  ASSERT_TRUE(tr.command(7, mean, sd).ok());  // look ahead: 4 predictions
  for (int i = 0; i < 4; ++i) predict_by_hand();
  EXPECT_EQ(tr.step(), 7);
  EXPECT_TRUE(tr.predicted());
  EXPECT_TRUE(test::same_bits(mean, m.head(7)));
  EXPECT_TRUE(test::same_bits(sd, P.diagonal().head(7).cwiseMax(0.0).cwiseSqrt()));
  // The observation of step 7 updates the look-ahead in place: predict ×4 then update, which
  // is predict ×3 then step.
  ASSERT_TRUE(tr.observe(7, obs.row(7).transpose(), Spi).ok());
  filter::GpAdfWorkspace ws2(model);
  Eigen::VectorXd m2 = m;
  Eigen::MatrixXd P2 = P;
  ASSERT_TRUE(filter::update(model, ws2, m2, P2, obs.row(7).transpose(), Spi, m2, P2).ok());
  EXPECT_TRUE(test::same_bits(tr.mean(), m2) && test::same_bits(tr.cov(), P2));
  EXPECT_FALSE(tr.predicted());

  // update() is the observation of the next step (8).
  ASSERT_TRUE(tr.update(obs.row(8).transpose(), Spi).ok());
  EXPECT_EQ(tr.step(), 8);
  ASSERT_TRUE(filter::step(model, ws2, m2, P2, obs.row(8).transpose(), Spi).ok());
  EXPECT_TRUE(test::same_bits(tr.mean(), m2) && test::same_bits(tr.cov(), P2));
}

TEST_F(TrackerFixture, StaleNonFiniteAndWrongSizeInputChangeNothing) {
  filter::Tracker tr(model, 1, filter::InnovationGate::off());
  tr.reset(task.initial_mean, task.initial_cov);
  ASSERT_TRUE(tr.observe(4, obs.row(4).transpose(), Spi).ok());
  tr.prepare();
  const Eigen::VectorXd m = tr.mean();
  const Eigen::MatrixXd P = tr.cov();
  const Eigen::VectorXd mn = tr.prediction_mean();
  auto unchanged = [&] {
    EXPECT_EQ(tr.step(), 4);
    EXPECT_TRUE(test::same_bits(tr.mean(), m) && test::same_bits(tr.cov(), P));
    EXPECT_TRUE(tr.prepared());
    EXPECT_TRUE(test::same_bits(tr.prediction_mean(), mn));
  };
  EXPECT_FALSE(tr.can_observe(4));
  EXPECT_FALSE(tr.can_observe(3));
  EXPECT_EQ(tr.observe(4, obs.row(5).transpose(), Spi).code, filter::StepCode::stale_step);
  EXPECT_EQ(tr.observe(1, obs.row(5).transpose(), Spi).code, filter::StepCode::stale_step);
  unchanged();
  Eigen::VectorXd bad = obs.row(5).transpose();
  bad(1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(tr.update(bad, Spi).code, filter::StepCode::non_finite_observation);
  EXPECT_EQ(tr.observe(9, bad, Spi).code, filter::StepCode::non_finite_observation);
  Eigen::MatrixXd badS = Spi;
  badS(2, 2) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(tr.update(obs.row(5).transpose(), badS).code, filter::StepCode::non_finite_observation);
  unchanged();
  EXPECT_THROW(tr.update(Eigen::VectorXd::Zero(2), Spi), Error);
  EXPECT_THROW(tr.reset(Eigen::VectorXd::Zero(3), task.initial_cov), Error);
  Eigen::VectorXd big(8), big_sd(8);
  EXPECT_THROW(tr.command(4, big, big_sd), Error);
  unchanged();
}

// Absurd but finite poses (the fault-injection attack of docs/reliability.md: 1e300 m, a huge
// Σ_π) and long predictions after them: every step either succeeds with a finite belief or fails
// and keeps it, so the command's mean and sd stay finite (NaN never reaches the robot).
TEST_F(TrackerFixture, AbsurdFinitePosesNeverMakeTheBeliefNonFinite) {
  filter::Tracker tr(model, 1, filter::InnovationGate::off());
  tr.reset(task.initial_mean, task.initial_cov);
  for (int k = 1; k <= 5; ++k) ASSERT_TRUE(tr.observe(k, obs.row(k).transpose(), Spi).ok());
  const double big = 1e300;
  const Eigen::Vector3d absurd[] = {{big, 0.1, 0.2}, {-big, big, big}, {1e6, -1e6, 1e6}, {5.0, 5.0, 5.0}};
  Eigen::VectorXd mean(7), sd(7);
  int failed = 0;
  auto finite_belief = [&](const char* what) {
    EXPECT_TRUE(tr.mean().allFinite() && tr.cov().allFinite()) << what << " at step " << tr.step();
    if (tr.prepared() && tr.prepare().ok()) {
      EXPECT_TRUE(tr.prediction_mean().allFinite() && tr.prediction_cov().allFinite()) << what;
    }
    tr.command(tr.step(), mean, sd);
    EXPECT_TRUE(mean.allFinite() && sd.allFinite()) << what << " at step " << tr.step();
  };
  for (const Eigen::Vector3d& p : absurd) {
    const long before = tr.step();
    const filter::StepResult r = tr.update(p, Spi);
    failed += !r.ok();
    // An update, or gated (the belief is the step's prediction): one step on; else kept.
    EXPECT_EQ(tr.step(), r.ok() || r.code == filter::StepCode::gated ? before + 1 : before);
    finite_belief("after an absurd pose");
    tr.predict_to(tr.step() + 40);
    finite_belief("40 predictions after it");
  }
  const Eigen::Matrix3d huge = big * Eigen::Matrix3d::Identity();
  failed += !tr.update(obs.row(6).transpose(), huge).ok();
  finite_belief("after a huge covariance");
  for (int k = 0; k < 200; ++k) tr.predict_to(tr.step() + 1);
  finite_belief("200 predictions later");
  RecordProperty("failed_updates", failed);
}

TEST_F(TrackerFixture, HoldMovesLinearlyTowardsThePrediction) {
  filter::Tracker tr(model, 1, filter::InnovationGate::off());
  tr.reset(task.initial_mean, task.initial_cov);
  ASSERT_TRUE(tr.update(obs.row(1).transpose(), Spi).ok());
  Eigen::VectorXd h(7);
  EXPECT_EQ(tr.hold(0.0, h), 0.0);
  EXPECT_FALSE(tr.prepared());  // α = 0 needs no prediction
  EXPECT_TRUE(test::same_bits(h, tr.mean().head(7)));
  EXPECT_EQ(tr.hold(0.25, h), 0.25);
  ASSERT_TRUE(tr.prepared());
  // Reference: the prediction by hand.
  filter::GpAdfWorkspace ws(model);
  Eigen::VectorXd mp(7);
  Eigen::MatrixXd Pp(7, 7);
  ASSERT_TRUE(filter::predict(model, ws, tr.mean(), tr.cov(), mp, Pp).ok());
  for (int i = 0; i < 7; ++i) EXPECT_EQ(h(i), tr.mean()(i) + 0.25 * (mp(i) - tr.mean()(i)));
  EXPECT_EQ(tr.hold(3.0, h), 1.0);  // clamped
  EXPECT_TRUE(test::same_bits(h, mp));
  EXPECT_EQ(tr.step(), 1);  // the hold never moves the belief
}

TEST(CorrectionSmoother, ClosedFormOfTheGeometricHandOver) {
  const double g = 0.6;
  filter::CorrectionSmoother s(2, g);
  EXPECT_TRUE(s.on());
  const Eigen::Vector2d delta(0.3, -0.2), zero = Eigen::Vector2d::Zero();
  s.correct(delta, zero);  // a correction −Δ (before − after = Δ): owed γΔ
  Eigen::VectorXd mean = Eigen::Vector2d(1.0, 2.0), sd = Eigen::Vector2d(0.1, 0.2);
  s.apply(0.0, mean, sd);
  EXPECT_NEAR(mean(0), 1.0 + g * 0.3, 1e-15);
  EXPECT_NEAR(mean(1), 2.0 - g * 0.2, 1e-15);
  EXPECT_NEAR(sd(0), std::sqrt(0.01 + g * g * 0.09), 1e-15);
  for (int i = 1; i <= 5; ++i) s.decay();  // five steps without correction
  EXPECT_NEAR(s.offset()(0), std::pow(g, 6) * 0.3, 1e-15);
  // Between steps the owed part decays continuously: γ^α.
  mean = zero;
  sd = zero;
  s.apply(0.5, mean, sd);
  EXPECT_NEAR(mean(1), -std::pow(g, 6.5) * 0.2, 1e-15);
  EXPECT_NEAR(sd(1), std::pow(g, 6.5) * 0.2, 1e-15);
  s.reset();
  EXPECT_EQ(s.offset().norm(), 0.0);
  EXPECT_FALSE(filter::CorrectionSmoother(3, 0.0).on());
  EXPECT_THROW(filter::CorrectionSmoother(2, 1.0), Error);
  EXPECT_THROW(filter::CorrectionSmoother(2, -0.1), Error);
  EXPECT_THROW(filter::CorrectionSmoother(-1, 0.5), Error);
}

TEST_F(TrackerFixture, AFarBeliefStepsTheSameWhateverTheCallersFloatingPointMode) {
  // A belief far from the data with a small covariance: its kernel exponentials are subnormal.
  // The filter flushes them itself (FlushDenormals in moments, predict and update), so the step
  // gives the same bits whether or not the caller had flush-to-zero on, and leaves the caller's
  // control word as it was.
  Eigen::VectorXd m = task.initial_mean;
  m.head(7).array() += 3.0;
  const Eigen::MatrixXd P = 1e-8 * Eigen::MatrixXd::Identity(m.size(), m.size());
  auto run = [&](Eigen::VectorXd& mo, Eigen::MatrixXd& Po) {
    filter::Tracker tr(model, 1, filter::InnovationGate::off());
    tr.reset(m, P);
    const filter::StepResult r = tr.update(obs.row(3).transpose(), Spi);
    mo = tr.mean();
    Po = tr.cov();
    return r.code;
  };
  Eigen::VectorXd m1, m2;
  Eigen::MatrixXd P1, P2;
  const auto before = FlushDenormals::control();
  const filter::StepCode c1 = run(m1, P1);
  EXPECT_EQ(FlushDenormals::control(), before);
  filter::StepCode c2;
  {
    const FlushDenormals caller;
    c2 = run(m2, P2);
  }
  EXPECT_EQ(c1, c2);
  EXPECT_TRUE(test::same_bits(m1, m2));
  EXPECT_TRUE(test::same_bits(P1, P2));
}
