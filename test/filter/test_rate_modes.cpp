// filter::Tracker with rate modes (filter::RateModes, an IMM over the phase rate's walk)
// against references that do not go through the tracker's IMM code:
//  - without switching (Π = I) the IMM is a bank of filters weighed by their evidence: each
//    mode's belief is filter::predict, + the mode's variance, filter::update run by hand, and
//    the reported belief is their mixture, checked against Monte Carlo samples of it;
//  - identical modes are the single filter, and their probabilities stay where they started;
//  - predicting only, the mode probabilities follow the Markov chain's closed form;
//  - a negative rate mean is projected onto 0 along the belief's regression;
//  - a glitch no mode explains is gated and the belief is the mixture of the predictions;
//  - RateModes' checks and the training helper's per-motion units.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include "tandem/core/error.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/filter/tracker.hpp"
#include "tandem/model/training.hpp"
#include "filter/gp_reference.hpp"
#include "test_util.hpp"

using namespace tandem;

namespace {

constexpr int D = 4, F = 2;

// The estimate projection onto ξ_r ≥ 0 (docs/filter.md "Rate modes"), written out: a negative
// mean of ξ_r moves along the belief's regression on ξ_r to 0, P kept.
void project(Eigen::VectorXd& m, const Eigen::MatrixXd& P, int r) {
  if (m(r) >= 0.0) return;
  const Eigen::VectorXd shift = P.col(r) * (m(r) / P(r, r));
  m -= shift;
  m(r) = 0.0;
}

// f of a random smooth dynamics whose component 2 behaves like a phase rate: a static output
// (zero increments, β ≡ 0) with a small walk, so that it stays where it starts.
gp::GpModel rate_like_f() {
  const gp::GpModel g = test::make_gp(25, D, D, 71);
  Eigen::MatrixXd Y = g.targets();
  Y.col(2).setZero();
  Eigen::VectorXd mean = g.mean();
  mean(2) = 0.0;
  gp::GpHyper h = g.hyper();
  h.log_sf(2) = std::log(1e-6);
  h.log_sn(2) = std::log(0.01);
  return gp::GpModel(g.inputs(), std::move(Y), std::move(h), std::move(mean));
}

struct Modes : ::testing::Test {
  std::shared_ptr<const gp::GpModel> f = std::make_shared<const gp::GpModel>(rate_like_f());
  std::shared_ptr<const gp::GpModel> h = std::make_shared<const gp::GpModel>(test::make_gp(25, D, F, 72));
  filter::GpAdfModel single{f, h};
  std::mt19937_64 rng{73};
  Eigen::VectorXd m0 = 0.2 * test::randn(D, 1, rng);
  Eigen::MatrixXd P0 = test::random_cov(D, 0.2, rng);
  Eigen::MatrixXd obs = 0.4 * test::randn(F, 12, rng);
  Eigen::MatrixXd Spi = 0.01 * Eigen::MatrixXd::Identity(F, F);

  // The fixture's model with these rate modes.
  filter::GpAdfModel with_modes(const filter::RateModes& rm) const {
    filter::GpAdfModel m = single;
    m.set_rate_modes(rm);
    return m;
  }
  // Two modes on component 2: no extra variance and `extra`, switching p_up and p_down per step.
  filter::GpAdfModel with_modes(double extra, double p_up, double p_down) const {
    return with_modes(filter::RateModes::two(2, extra, p_up, p_down));
  }
};

}  // namespace

TEST_F(Modes, WithoutSwitchingTheyAreABankOfFiltersWeighedByTheirEvidence) {
  filter::RateModes rm = filter::RateModes::two(2, 0.05, 0.1, 0.1);
  rm.transition[0] = {1.0, 0.0, 0.0, 0.0};
  rm.transition[1] = {0.0, 1.0, 0.0, 0.0};
  rm.initial[0] = 0.3;
  rm.initial[1] = 0.7;
  const filter::GpAdfModel model = with_modes(rm);
  filter::Tracker tr(model, 1, filter::InnovationGate::off());
  tr.reset(m0, P0);
  ASSERT_EQ(tr.modes(), 2);

  // The reference bank, by hand: per mode predict, add the mode's variance, update.
  filter::GpAdfWorkspace ws(single);
  Eigen::VectorXd m[2] = {m0, m0}, mp(D);
  Eigen::MatrixXd P[2] = {P0, P0}, Pp(D, D);
  double logw[2] = {std::log(0.3), std::log(0.7)};
  for (int k = 0; k < obs.cols(); ++k) {
    const double c1 = 1.0 / (1.0 + std::exp(logw[0] - logw[1]));  // the modes' weights before the update
    Eigen::VectorXd mh_mix = Eigen::VectorXd::Zero(F);
    for (int j = 0; j < 2; ++j) {
      ASSERT_TRUE(filter::predict(single, ws, m[j], P[j], mp, Pp).ok());
      Pp(2, 2) += rm.extra_var[static_cast<size_t>(j)];
      project(mp, Pp, 2);
      const filter::StepResult r = filter::update(single, ws, mp, Pp, obs.col(k), Spi, m[j], P[j]);
      ASSERT_TRUE(r.ok());
      project(m[j], P[j], 2);
      logw[j] += r.log_likelihood;
      mh_mix += (j == 0 ? 1.0 - std::max(c1, 1e-9) : std::max(c1, 1e-9)) * ws.mh;
    }
    const filter::StepResult r = tr.update(obs.col(k), Spi);
    ASSERT_TRUE(r.ok()) << k;
    // The predicted observation is the modes' mixture Σ c_j m_h,j.
    EXPECT_LT((tr.predicted_observation() - mh_mix).cwiseAbs().maxCoeff(), 1e-8) << k;
    const double w1 = 1.0 / (1.0 + std::exp(logw[0] - logw[1]));
    EXPECT_NEAR(tr.mode_probabilities()(1), std::max(w1, 1e-9), 1e-9) << k;
  }
  // Both modes stayed in play (the test would not test the mixing otherwise).
  const double w1 = tr.mode_probabilities()(1);
  ASSERT_GT(w1, 0.01);
  ASSERT_LT(w1, 0.99);
  const Eigen::VectorXd mean = (1 - w1) * m[0] + w1 * m[1];
  EXPECT_LT((tr.mean() - mean).cwiseAbs().maxCoeff(), 1e-9);

  // The reported belief against Monte Carlo samples of the mixture (1 − w1) N(m0, P0) + w1 N(m1, P1).
  const int n = 200000;
  const Eigen::MatrixXd L0 = P[0].llt().matrixL(), L1 = P[1].llt().matrixL();
  std::mt19937_64 g(74);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(D);
  Eigen::MatrixXd sq = Eigen::MatrixXd::Zero(D, D);
  for (int i = 0; i < n; ++i) {
    const bool one = u(g) < w1;
    const Eigen::VectorXd x = (one ? m[1] : m[0]) + (one ? L1 : L0) * test::randn(D, 1, g);
    sum += x;
    sq += x * x.transpose();
  }
  const Eigen::VectorXd mc_mean = sum / n;
  const Eigen::MatrixXd mc_cov = sq / n - mc_mean * mc_mean.transpose();
  for (int a = 0; a < D; ++a) {
    const double se = std::sqrt(tr.cov()(a, a) / n);
    EXPECT_NEAR(tr.mean()(a), mc_mean(a), 5 * se) << a;
    for (int b = 0; b < D; ++b) {
      const double se_ab = std::sqrt((tr.cov()(a, a) * tr.cov()(b, b) + tr.cov()(a, b) * tr.cov()(a, b)) / n);
      EXPECT_NEAR(tr.cov()(a, b), mc_cov(a, b), 5 * se_ab + 1e-12) << a << "," << b;
    }
  }
}

TEST_F(Modes, ANegativeRateMeanIsProjectedAlongItsRegression) {
  // Both modes start from N(m0, P0) with ξ_2 well below 0: after one prediction each mode's
  // prediction is projected onto ξ_2 = 0, and the tracker's prediction is their mixture.
  const filter::GpAdfModel model = with_modes(0.05, 0.1, 0.3);
  filter::Tracker tr(model, 1, filter::InnovationGate::off());
  Eigen::VectorXd start = m0;
  start(2) = -1.0;
  tr.reset(start, P0);
  ASSERT_TRUE(tr.predict_to(1).ok());
  filter::GpAdfWorkspace ws(single);
  Eigen::VectorXd mp(D), mix = Eigen::VectorXd::Zero(D);
  Eigen::MatrixXd Pp(D, D);
  const double c1 = 0.1 / 0.4;  // stationary, and the chain keeps it
  for (int j = 0; j < 2; ++j) {
    ASSERT_TRUE(filter::predict(single, ws, start, P0, mp, Pp).ok());
    ASSERT_LT(mp(2), -0.1);  // the unconstrained prediction is negative: the test tests something
    Pp(2, 2) += j == 0 ? 0.0 : 0.05;
    const Eigen::VectorXd before = mp;
    project(mp, Pp, 2);
    EXPECT_EQ(mp(2), 0.0);
    EXPECT_GT((mp - before).cwiseAbs().maxCoeff(), 0.1);
    mix += (j == 0 ? 1.0 - c1 : c1) * mp;
  }
  EXPECT_NEAR(tr.mean()(2), 0.0, 1e-12);
  EXPECT_LT((tr.mean() - mix).cwiseAbs().maxCoeff(), 1e-12);
  // A positive rate is left alone: the identical-modes test below runs without projections.
}

TEST_F(Modes, IdenticalModesAreTheSingleFilterAndKeepTheirProbabilities) {
  const filter::GpAdfModel model = with_modes(0.0, 0.2, 0.3);
  filter::Tracker a(model, 1, filter::InnovationGate::off()), b(single, 1, filter::InnovationGate::off());
  // The "rate" (component 2) well above 0, so that the projection onto ξ_2 ≥ 0 never acts.
  Eigen::VectorXd start = m0;
  start(2) = 1.5;
  a.reset(start, P0);
  b.reset(start, P0);
  for (int k = 0; k < obs.cols(); ++k) {
    if (k % 4 == 3) {  // a dropout, then an in-place observation of the looked-ahead step
      ASSERT_TRUE(a.predict_to(a.step() + 1).ok());
      ASSERT_TRUE(b.predict_to(b.step() + 1).ok());
      ASSERT_TRUE(a.observe(a.step(), obs.col(k), Spi).ok());
      ASSERT_TRUE(b.observe(b.step(), obs.col(k), Spi).ok());
    } else {
      const filter::StepResult ra = a.update(obs.col(k), Spi), rb = b.update(obs.col(k), Spi);
      ASSERT_TRUE(ra.ok() && rb.ok()) << k;
      EXPECT_NEAR(ra.log_likelihood, rb.log_likelihood, 1e-9) << k;
      EXPECT_NEAR(ra.nis, rb.nis, 1e-9) << k;
    }
    ASSERT_GT(b.mean()(2), 0.5) << k;  // the projection (of a negative mean) stayed idle
    EXPECT_LT((a.mean() - b.mean()).cwiseAbs().maxCoeff(), 1e-10) << k;
    EXPECT_LT((a.cov() - b.cov()).cwiseAbs().maxCoeff(), 1e-10) << k;
    EXPECT_NEAR(a.mode_probabilities()(1), 0.2 / 0.5, 1e-12) << k;  // stationary: p_up / (p_up + p_down)
  }
}

TEST_F(Modes, PredictingOnlyTheProbabilitiesFollowTheMarkovChain) {
  filter::RateModes rm = filter::RateModes::two(2, 0.01, 0.05, 0.2);
  rm.initial[0] = 1.0;
  rm.initial[1] = 0.0;
  const filter::GpAdfModel model = with_modes(rm);
  filter::Tracker tr(model, 1, filter::InnovationGate::off());
  tr.reset(m0, P0);
  // μ₁(k) = π₁ + (μ₁(0) − π₁)(1 − p_up − p_down)^k, π₁ = p_up / (p_up + p_down).
  const double pi1 = 0.05 / 0.25;
  for (int k = 1; k <= 10; ++k) {
    ASSERT_TRUE(tr.predict_to(k).ok());
    EXPECT_NEAR(tr.mode_probabilities()(1), pi1 + (0.0 - pi1) * std::pow(0.75, k), 1e-12) << k;
  }
  // The changing mode's extra variance reaches the belief: the rate component is wider than the
  // single filter's after the same predictions.
  filter::Tracker one(single, 1, filter::InnovationGate::off());
  one.reset(m0, P0);
  ASSERT_TRUE(one.predict_to(10).ok());
  EXPECT_GT(tr.cov()(2, 2), one.cov()(2, 2) + 0.5 * 0.01);
}

TEST_F(Modes, AGlitchNoModeExplainsIsGatedAndTheBeliefIsTheMixedPrediction) {
  const filter::GpAdfModel model = with_modes(0.05, 0.1, 0.3);
  filter::Tracker tr(model, 1, filter::InnovationGate{1e-4, 0});
  tr.reset(m0, P0);
  for (int k = 0; k < 6; ++k) ASSERT_TRUE(tr.update(obs.col(k), Spi).ok()) << k;
  ASSERT_TRUE(tr.prepare().ok());
  const Eigen::VectorXd pred_m = tr.prediction_mean();
  const Eigen::MatrixXd pred_P = tr.prediction_cov();
  const Eigen::VectorXd glitch = obs.col(6).array() + 50.0;
  const filter::StepResult r = tr.update(glitch, Spi);
  EXPECT_EQ(r.code, filter::StepCode::gated);
  EXPECT_GT(r.nis, 1e3);  // smallest over the modes, far above the threshold (≈ 18 for F = 2)
  EXPECT_EQ(tr.gated(), 1);
  EXPECT_EQ(tr.step(), 7);
  EXPECT_TRUE(tr.predicted());
  EXPECT_TRUE(test::same_bits(tr.mean(), pred_m));
  EXPECT_TRUE(test::same_bits(tr.cov(), pred_P));
  // The next clean observation is taken again.
  EXPECT_TRUE(tr.update(obs.col(7), Spi).ok());
}

TEST(RateModesSettings, ChecksAndPerMotionUnits) {
  filter::RateModes rm = filter::RateModes::two(1, 0.1, 0.2, 0.4);
  EXPECT_EQ(rm.validate(3), "");
  EXPECT_NEAR(rm.initial[1], 1.0 / 3.0, 1e-15);
  EXPECT_NE(rm.validate(1), "");  // the rate index outside the state
  filter::RateModes bad = rm;
  bad.transition[0][1] = 0.5;  // the row sums to 1.3
  EXPECT_NE(bad.validate(3), "");
  bad = rm;
  bad.extra_var[1] = -1.0;
  EXPECT_NE(bad.validate(3), "");
  bad = rm;
  bad.initial[0] = 0.9;
  EXPECT_NE(bad.validate(3), "");
  bad.count = 5;
  EXPECT_NE(bad.validate(3), "");
  EXPECT_THROW(filter::RateModes::two(1, 0.1, 0.0, 0.4), Error);
  filter::GpAdfModel m(std::make_shared<const gp::GpModel>(test::make_gp(10, 3, 3, 5)),
                       std::make_shared<const gp::GpModel>(test::make_gp(10, 3, 2, 6)));
  bad = rm;
  bad.transition[1][1] = 2.0;
  EXPECT_THROW(m.set_rate_modes(bad), Error);
  EXPECT_FALSE(m.rate_modes().on());  // a refused setting changes nothing

  // Per mean motion: K = 1/ρ̄ steps; a change starts with probability 1 − e^{−up ρ̄} per step,
  // and the changing mode's walk adds σ(X_c)² − σ(X_s)² (rate_walk_step_sd) per step.
  const double rbar = 0.01;
  const filter::RateModes t = model::two_rate_modes(1, rbar, 0.2, 1.0, 1.0, 4.0);
  EXPECT_NEAR(t.transition[0][1], 1.0 - std::exp(-0.01), 1e-15);
  EXPECT_NEAR(t.transition[1][0], 1.0 - std::exp(-0.04), 1e-15);
  const double s_s = 0.2 * rbar * std::sqrt(rbar), s_c = 1.0 * rbar * std::sqrt(rbar);
  EXPECT_NEAR(t.extra_var[1], s_c * s_c - s_s * s_s, 1e-20);
  EXPECT_EQ(t.extra_var[0], 0.0);
  EXPECT_EQ(t.walk[1], 1.0);
  // Over one mean motion the expected number of changes started from the steady mode is ≈ up.
  EXPECT_NEAR(t.transition[0][1] / rbar, 1.0, 0.01);
  EXPECT_THROW(model::two_rate_modes(1, rbar, 0.5, 0.2, 1.0, 4.0), Error);  // changing < steady
}
