// The tracker's innovation gate (filter::InnovationGate): the threshold is the χ²_F quantile;
// observations drawn from the filter's own predictive distribution N(m_h, S) are gated at the
// false-alarm rate (Monte Carlo); a glitch leaves exactly the dropout's belief (the prediction)
// and counts; with the gate off it is the plain update; re-acquisition opens the gate after the
// configured run without an accepted observation, and re-arms once one passes again.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/Cholesky>

#include "filter/tracker_fixture.hpp"
#include "tandem/core/chi_square.hpp"
#include "tandem/core/error.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/filter/tracker.hpp"

using namespace tandem;

namespace {

struct GateFixture : test::TrackerFixture {
  // The belief after the first `k` observations (taken without a gate: this fixture's model is
  // not calibrated to its observations), then the tracker's gate set to `gate`.
  void settle(filter::Tracker& tr, int k, const filter::InnovationGate& gate = filter::InnovationGate{}) {
    tr.set_gate(filter::InnovationGate::off());
    tr.reset(task.initial_mean, task.initial_cov);
    for (int i = 1; i <= k; ++i) ASSERT_TRUE(tr.update(obs.row(i).transpose(), Spi).ok()) << i;
    tr.set_gate(gate);
  }
};

}  // namespace

TEST_F(GateFixture, ThresholdIsTheChiSquareQuantile) {
  filter::Tracker tr(model, 1, filter::InnovationGate{0.01, 6});
  EXPECT_DOUBLE_EQ(tr.gate_threshold(), chi_square_quantile_upper(0.01, 3));
  EXPECT_NEAR(tr.gate_threshold(), 11.345, 1e-3);  // χ²_3 tables
  filter::Tracker def(model);
  EXPECT_EQ(def.gate().false_alarm, filter::InnovationGate::kDefaultFalseAlarm);
  EXPECT_TRUE(std::isinf(filter::Tracker(model, 1, filter::InnovationGate::off()).gate_threshold()));
  EXPECT_EQ(filter::InnovationGate::for_period(0.05).reacquire_after, 6);
  EXPECT_EQ(filter::InnovationGate::for_period(0.005).reacquire_after, 60);
  EXPECT_EQ(filter::InnovationGate::for_period(0.004, 1e-3, 0.0).reacquire_after, 0);
  EXPECT_THROW(filter::Tracker(model, 1, filter::InnovationGate{0.7, 6}), Error);
  EXPECT_THROW(filter::Tracker(model, 1, filter::InnovationGate{-1e-3, 6}), Error);
  EXPECT_THROW(filter::Tracker(model, 1, filter::InnovationGate{1e-3, -1}), Error);
  EXPECT_THROW(filter::InnovationGate::for_period(0.0), Error);
  // The scale of a model whose S is wider than its innovations (model::TaskModel::nis_scale).
  EXPECT_DOUBLE_EQ(filter::Tracker(model, 1, filter::InnovationGate{0.01, 6, 0.05}).gate_threshold(),
                   0.05 * chi_square_quantile_upper(0.01, 3));
  EXPECT_THROW(filter::Tracker(model, 1, filter::InnovationGate{0.01, 6, 0.0}), Error);
  EXPECT_THROW(filter::Tracker(model, 1, filter::InnovationGate{0.01, 6, 1.5}), Error);
  EXPECT_THROW(tr.set_gate(filter::InnovationGate{NAN, 6}), Error);
  EXPECT_DOUBLE_EQ(tr.gate_threshold(), chi_square_quantile_upper(0.01, 3));  // unchanged
}

TEST_F(GateFixture, GatesItsOwnPredictiveDrawsAtTheFalseAlarmRate) {
  // π ~ N(m_h, S) with S = S_h + Σ_π the filter's own predicted observation covariance: the NIS
  // is then χ²_3 exactly, and the gate must turn away a fraction α of them.
  filter::Tracker probe(model);
  settle(probe, 10, filter::InnovationGate::off());
  const Eigen::VectorXd m10 = probe.mean();  // the belief every draw starts from
  const Eigen::MatrixXd P10 = probe.cov();
  ASSERT_TRUE(probe.update(obs.row(11).transpose(), Spi).ok());
  const Eigen::VectorXd mh = probe.workspace().mh;
  const Eigen::MatrixXd S = probe.workspace().S;
  const Eigen::MatrixXd L = S.llt().matrixL();
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g;
  const double alpha = 0.05;
  const int n = 3000;
  int gated = 0;
  filter::Tracker tr(model, 1, filter::InnovationGate{alpha, 0});
  for (int i = 0; i < n; ++i) {
    tr.reset(m10, P10, 10);
    const Eigen::Vector3d z(g(rng), g(rng), g(rng));
    const filter::StepResult r = tr.update(mh + L * z, Spi);
    ASSERT_TRUE(r.ok() || r.code == filter::StepCode::gated);
    EXPECT_NEAR(r.nis, z.squaredNorm(), 1e-9 * (1.0 + z.squaredNorm()));
    gated += r.code == filter::StepCode::gated;
  }
  const double sd = std::sqrt(n * alpha * (1 - alpha));
  EXPECT_NEAR(gated, n * alpha, 4 * sd);
}

TEST_F(GateFixture, AGlitchLeavesTheDropoutsBeliefAndIsCounted) {
  filter::Tracker tr(model), dropout(model), ungated(model);
  settle(tr, 12);
  settle(dropout, 12);
  settle(ungated, 12, filter::InnovationGate::off());
  const Eigen::VectorXd glitch = obs.row(13).transpose() + Eigen::Vector3d(1000.0, 0.0, 0.0);
  const filter::StepResult r = tr.update(glitch, Spi);
  EXPECT_EQ(r.code, filter::StepCode::gated);
  EXPECT_GT(r.nis, tr.gate_threshold());
  EXPECT_EQ(tr.gated(), 1);
  EXPECT_EQ(tr.step(), 13);
  EXPECT_TRUE(tr.predicted());
  ASSERT_TRUE(dropout.predict_to(13).ok());
  EXPECT_TRUE(test::same_bits(tr.mean(), dropout.mean()));
  EXPECT_TRUE(test::same_bits(tr.cov(), dropout.cov()));
  // The next observation is taken as after a dropout (the filter's own predicted observation:
  // inside the gate).
  ASSERT_TRUE(dropout.prepare().ok());
  filter::Tracker look(model);
  settle(look, 12, filter::InnovationGate::off());
  ASSERT_TRUE(look.predict_to(13).ok());
  ASSERT_TRUE(look.update(obs.row(14).transpose(), Spi).ok());
  const Eigen::VectorXd inside = look.workspace().mh;
  ASSERT_TRUE(tr.update(inside, Spi).ok());
  ASSERT_TRUE(dropout.observe(14, inside, Spi).ok());
  EXPECT_TRUE(test::same_bits(tr.mean(), dropout.mean()));
  // Without the gate the glitch is an update like any other.
  const filter::StepResult u = ungated.update(glitch, Spi);
  EXPECT_NE(u.code, filter::StepCode::gated);
  EXPECT_EQ(ungated.gated(), 0);
  // observe() of a step already predicted (a command looked ahead) gates in place.
  filter::Tracker ahead(model);
  settle(ahead, 12);
  ASSERT_TRUE(ahead.predict_to(13).ok());
  const Eigen::VectorXd before = ahead.mean();
  EXPECT_EQ(ahead.observe(13, glitch, Spi).code, filter::StepCode::gated);
  EXPECT_TRUE(test::same_bits(ahead.mean(), before));
  EXPECT_TRUE(ahead.predicted() && ahead.can_observe(13));
}

TEST_F(GateFixture, ReacquiresAPersonWhoReallyMovedAndReArms) {
  const long R = 4;
  filter::Tracker tr(model, 1, filter::InnovationGate{1e-4, R});
  settle(tr, 8, filter::InnovationGate{1e-4, R});
  const Eigen::Vector3d jump(0.0, 0.5, 0.0);
  // Steps 9 … 8 + R: gated (R steps since the last accepted one is not more than R).
  for (int k = 9; k <= 8 + R; ++k) {
    EXPECT_EQ(tr.update(obs.row(k).transpose() + jump, Spi).code, filter::StepCode::gated) << k;
    EXPECT_FALSE(tr.gate_open());
  }
  // Step 9 + R: more than R steps without an accepted observation: the gate opens, it is taken.
  const filter::StepResult r = tr.update(obs.row(9 + R).transpose() + jump, Spi);
  EXPECT_TRUE(r.ok());
  EXPECT_GT(r.nis, tr.gate_threshold());
  EXPECT_EQ(tr.reacquisitions(), 1);
  EXPECT_TRUE(tr.gate_open());
  EXPECT_EQ(tr.gated(), R);
  // While open, every observation is taken, however far; one inside the gate re-arms it.
  EXPECT_TRUE(tr.update(obs.row(10 + R).transpose() + 3.0 * jump, Spi).ok());
  EXPECT_EQ(tr.reacquisitions(), 1);
  EXPECT_TRUE(tr.gate_open());
  // The filter's own predicted observation of the next step (its prediction's m_h): inside.
  filter::Tracker look(model, 1, filter::InnovationGate::off());
  look.reset(tr.mean(), tr.cov(), tr.step());
  ASSERT_TRUE(look.update(obs.row(11 + R).transpose(), Spi).ok());
  const filter::StepResult in = tr.update(look.workspace().mh, Spi);
  ASSERT_TRUE(in.ok());
  EXPECT_LT(in.nis, 1e-12);
  EXPECT_FALSE(tr.gate_open());
  const int k = 12 + R;
  EXPECT_EQ(tr.update(obs.row(k).transpose() + Eigen::Vector3d(1000.0, 0, 0), Spi).code, filter::StepCode::gated);
  // A long dropout counts as time without an accepted observation: the next pose opens the gate.
  filter::Tracker lost(model, 1, filter::InnovationGate{1e-4, R});
  settle(lost, 8, filter::InnovationGate{1e-4, R});
  ASSERT_TRUE(lost.predict_to(8 + R).ok());
  EXPECT_EQ(lost.update(obs.row(9 + R).transpose() + Eigen::Vector3d(0, 1000.0, 0), Spi).code, filter::StepCode::ok);
  EXPECT_EQ(lost.reacquisitions(), 1);
  // open_gate(): re-acquisition on the caller's clock (tandemd's time since the last pose).
  filter::Tracker forced(model, 1, filter::InnovationGate{1e-4, 0});
  settle(forced, 8, filter::InnovationGate{1e-4, 0});
  EXPECT_EQ(forced.update(obs.row(9).transpose() + Eigen::Vector3d(0, 1000.0, 0), Spi).code, filter::StepCode::gated);
  forced.open_gate();
  EXPECT_TRUE(forced.update(obs.row(10).transpose() + Eigen::Vector3d(0, 1000.0, 0), Spi).ok());
  EXPECT_EQ(forced.reacquisitions(), 1);
  EXPECT_TRUE(forced.gate_open());
  // While open, an observation outside the gate is taken with S inflated by γ = NIS / threshold:
  // the correction is (1/γ) of the plain one, so the farther off, the less it moves the belief.
  auto open_shift = [&](double off) {
    filter::Tracker t(model, 1, filter::InnovationGate{1e-4, 0});
    settle(t, 8, filter::InnovationGate{1e-4, 0});
    t.open_gate();
    const Eigen::VectorXd before_pred = [&] {
      filter::Tracker p(model);
      settle(p, 8, filter::InnovationGate::off());
      EXPECT_TRUE(p.predict_to(9).ok());
      return Eigen::VectorXd(p.mean());
    }();
    filter::Tracker plain(model);
    settle(plain, 8, filter::InnovationGate::off());
    const Eigen::VectorXd pi = obs.row(9).transpose() + Eigen::Vector3d(0, off, 0);
    const filter::StepResult r = t.update(pi, Spi);
    const filter::StepResult u = plain.update(pi, Spi);
    EXPECT_TRUE(r.ok() && u.ok());
    EXPECT_NEAR(r.inflation, r.nis / t.gate_threshold(), 1e-12 * r.inflation);
    // (m − m̂) = (1/γ) × the plain update's correction.
    EXPECT_LT(((t.mean() - before_pred) - (plain.mean() - before_pred) / r.inflation).norm(),
              1e-9 * (1.0 + (plain.mean() - before_pred).norm()));
    return (t.mean() - before_pred).norm();
  };
  const double s1 = open_shift(1.0), s10 = open_shift(10.0), s1000 = open_shift(1000.0);
  EXPECT_GT(s1, s10);
  EXPECT_GT(s10, s1000);
  EXPECT_LT(s1000, 1e-2 * s1);
  // reacquire_after = 0: gated for good.
  filter::Tracker never(model, 1, filter::InnovationGate{1e-4, 0});
  settle(never, 8, filter::InnovationGate{1e-4, 0});
  for (int i = 9; i < 30; ++i) EXPECT_EQ(never.update(obs.row(i).transpose() + jump, Spi).code, filter::StepCode::gated);
  EXPECT_EQ(never.reacquisitions(), 0);
}
