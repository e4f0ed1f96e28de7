// The innovation gate's jump test (filter::InnovationGate::jump_factor, docs/filter.md "Jump
// test") against the rule written out in this file: a single glitch, a burst, a fast but
// continuous motion and a real jump (re-acquisition) give exactly the steps the rule gates;
// gated steps leave the belief of a tracker that never saw them (dropouts), bit for bit; a glitch
// as the gate opens is still gated, once; with the
// factor 0, without a step limit in the model, or with the observation's own covariance wide
// enough, nothing is a jump. The fixture's NIS gate is set lenient (α = 1e-300), and a run with
// the jump test off checks that it gates none of these observations, so what is gated here is
// the jump test's doing.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "filter/tracker_fixture.hpp"
#include "tandem/core/error.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/filter/tracker.hpp"
#include "test_util.hpp"

using namespace tandem;

namespace {

// A lenient NIS gate: the fixture's filter drifts from its observations (NIS up to ~300 on the
// clean path), and χ²_3(1 − 1e-300) ≈ 1.4e3.
constexpr double kAlpha = 1e-300;
constexpr double kFactor = 2.0;
constexpr long kReacquire = 5;
constexpr int kSettle = 10;

// z = √χ²_1(1 − α), from the normal quantile: P(|N(0,1)| > z) = α, by bisection on erfc.
double two_sided_z(double alpha) {
  double lo = 0.0, hi = 40.0;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (std::erfc(mid / std::sqrt(2.0)) > alpha ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// The rule (docs/filter.md "Jump test"), for observations y.row(k) of consecutive steps k with a
// variance var per channel, the NIS gate never firing: true where the observation is gated.
std::vector<bool> reference_jumps(const Eigen::MatrixXd& y, int first, const Eigen::VectorXd& L, double var) {
  const double z = two_sided_z(kAlpha);
  auto far = [&](int k, int ref, long g) {
    for (Eigen::Index i = 0; i < L.size(); ++i)
      if (std::abs(y(k, i) - y(ref, i)) > kFactor * static_cast<double>(g) * L(i) + z * std::sqrt(2.0 * var))
        return true;
    return false;
  };
  std::vector<bool> gated(static_cast<size_t>(y.rows()), false);
  int prev = first - 1, acc = first - 1;
  bool in_jump = false, open_glitch = false;
  for (int k = first; k < y.rows(); ++k) {
    bool g = false;
    if (k - acc > kReacquire) {
      // The gate is open: taken, unless it jumped from the previous pose and not back to the last
      // accepted one; one pose at most.
      g = far(k, prev, k - prev) && !(in_jump && !far(k, acc, k - acc)) && !open_glitch;
      in_jump = open_glitch = g;
    } else {
      open_glitch = false;
      const bool from_prev = far(k, prev, k - prev);
      if (!in_jump)
        in_jump = from_prev;
      else if (from_prev && !far(k, acc, k - acc))
        in_jump = false;
      g = in_jump;
    }
    gated[static_cast<size_t>(k)] = g;
    prev = k;
    if (!g) acc = k;
  }
  return gated;
}

struct JumpFixture : test::TrackerFixture {
  // A pose σ of 10 µm: z ≈ 37 at this α, so the noise margin is z √(2σ²) ≈ 0.5 mm.
  JumpFixture() { Spi = 1e-10 * Eigen::MatrixXd::Identity(3, 3); }
  filter::GpAdfModel limited = with_limit();
  filter::InnovationGate gate{kAlpha, kReacquire, 1.0, kFactor};

  // The fixture's model with the step limit of its own observations.
  filter::GpAdfModel with_limit() const {
    filter::GpAdfModel m = model;
    const Eigen::Index T = obs.rows();
    m.set_observation_step_limit(
        (obs.bottomRows(T - 1) - obs.topRows(T - 1)).cwiseAbs().colwise().maxCoeff().transpose());
    return m;
  }
  // The first kSettle observations taken without a gate, then `g`.
  void settle(filter::Tracker& tr, const filter::InnovationGate& g) {
    tr.set_gate(filter::InnovationGate::off());
    tr.reset(task.initial_mean, task.initial_cov);
    for (int i = 1; i <= kSettle; ++i) ASSERT_TRUE(tr.update(obs.row(i).transpose(), Spi).ok()) << i;
    tr.set_gate(g);
  }
  // The fixture's path (x moves 5.1 mm per step, the limit) with: a glitch of +40 mm in x at 14;
  // a burst of it at 20–23; from 25 a person moving 4 mm per step more in x (1.8× the limit,
  // within c = 2) who stays 20 mm off from 29; from 34 a real jump of another 100 mm.
  Eigen::MatrixXd attacked() const {
    Eigen::MatrixXd y = obs;
    y(14, 0) += 0.04;
    for (int k = 20; k <= 23; ++k) y(k, 0) += 0.04;
    for (int k = 25; k < y.rows(); ++k) y(k, 0) += std::min(0.02, 0.004 * (k - 24));
    for (int k = 34; k < y.rows(); ++k) y(k, 0) += 0.1;
    return y;
  }
};

}  // namespace

TEST_F(JumpFixture, GatesExactlyTheStepsOfTheRuleAndLeavesTheirDropoutsBelief) {
  const Eigen::MatrixXd y = attacked();
  const std::vector<bool> ref = reference_jumps(y, kSettle + 1, limited.observation_step_limit(), Spi(0, 0));
  // The cases mean what they say: the glitch and the burst are gated and end at once, the
  // continuous motion is not a jump, the real jump is gated until the gate opens.
  for (int k : {14, 20, 21, 22, 23, 34, 35, 36, 37, 38}) ASSERT_TRUE(ref[static_cast<size_t>(k)]) << k;
  for (int k : {15, 24, 26, 27, 28, 29, 30, 33, 39}) ASSERT_FALSE(ref[static_cast<size_t>(k)]) << k;

  filter::Tracker tr(limited, 1, gate), off(limited, 1, gate), drop(limited, 1, gate);
  settle(tr, gate);
  filter::InnovationGate no_jump = gate;
  no_jump.jump_factor = 0.0;
  settle(off, no_jump);
  settle(drop, filter::InnovationGate::off());
  ASSERT_TRUE(tr.jump_test_on());
  EXPECT_FALSE(off.jump_test_on());
  long jumps = 0;
  for (int k = kSettle + 1; k < y.rows(); ++k) {
    const filter::StepResult r = tr.observe(k, y.row(k).transpose(), Spi);
    const bool gated = r.code == filter::StepCode::gated;
    EXPECT_EQ(gated, ref[static_cast<size_t>(k)]) << "step " << k;
    EXPECT_TRUE(gated || r.ok()) << k;
    jumps += gated;
    // Without the jump test the lenient NIS gate takes every one of them.
    EXPECT_TRUE(off.observe(k, y.row(k).transpose(), Spi).ok()) << k;
    if (k <= 33) {  // before the re-acquisition (taken through the open gate's soft update)
      if (!ref[static_cast<size_t>(k)]) {
        ASSERT_TRUE(drop.observe(k, y.row(k).transpose(), Spi).ok()) << k;
      }
      ASSERT_TRUE(drop.predict_to(k).ok());
      EXPECT_TRUE(test::same_bits(tr.mean(), drop.mean())) << k;
      EXPECT_TRUE(test::same_bits(tr.cov(), drop.cov())) << k;
    }
  }
  EXPECT_EQ(tr.jumps(), jumps);
  EXPECT_EQ(tr.gated(), jumps);
  EXPECT_EQ(off.gated(), 0);
  EXPECT_EQ(tr.reacquisitions(), 1);  // the real jump, once
  EXPECT_EQ(off.reacquisitions(), 0);
}

TEST_F(JumpFixture, AGlitchAsTheGateOpensIsGatedOnceAndThePersonIsTakenAfterIt) {
  // The attacked path, continued to 49 steps at its last step. A +40 mm glitch exactly where the
  // gate opens after the real jump (39); a second real jump, 100 mm back, at 41 (gated 41–45 as a
  // jump, the gate open from 46) and a −40 mm glitch as it opens (46). Each glitch is gated, and
  // the pose after it, where the person moved for good, is taken.
  Eigen::MatrixXd y(49, 3);
  y.topRows(obs.rows()) = attacked();
  const Eigen::RowVectorXd step = obs.row(39) - obs.row(38);
  for (Eigen::Index k = obs.rows(); k < y.rows(); ++k) y.row(k) = y.row(k - 1) + step;
  for (int k = 41; k < y.rows(); ++k) y(k, 0) -= 0.1;
  y(39, 0) += 0.04;
  y(46, 0) -= 0.04;
  const std::vector<bool> ref = reference_jumps(y, kSettle + 1, limited.observation_step_limit(), Spi(0, 0));
  for (int k : {34, 35, 36, 37, 38, 39, 41, 42, 43, 44, 45, 46}) ASSERT_TRUE(ref[static_cast<size_t>(k)]) << k;
  for (int k : {33, 40, 47, 48}) ASSERT_FALSE(ref[static_cast<size_t>(k)]) << k;

  filter::Tracker tr(limited, 1, gate);
  settle(tr, gate);
  long gated = 0;
  for (int k = kSettle + 1; k < y.rows(); ++k) {
    const filter::StepResult r = tr.observe(k, y.row(k).transpose(), Spi);
    EXPECT_EQ(r.code == filter::StepCode::gated, ref[static_cast<size_t>(k)]) << "step " << k;
    EXPECT_TRUE(r.code == filter::StepCode::gated || r.ok()) << k;
    gated += r.code == filter::StepCode::gated;
  }
  EXPECT_EQ(tr.jumps(), gated);
  EXPECT_EQ(tr.reacquisitions(), 2);  // the two real jumps, once each
}

TEST_F(JumpFixture, NothingIsAJumpWithoutTheFactorTheLimitOrWithAWideCovariance) {
  const Eigen::MatrixXd y = attacked();
  // The model without a step limit (old model files) and a factor of 0: no jump test.
  filter::Tracker plain(model, 1, gate);
  EXPECT_FALSE(plain.jump_test_on());
  // A pose that says it is uncertain by 0.1 m: the 40 mm glitch is within its own noise.
  const Eigen::MatrixXd wide = 1e-2 * Eigen::MatrixXd::Identity(3, 3);
  const std::vector<bool> ref = reference_jumps(y, kSettle + 1, limited.observation_step_limit(), wide(0, 0));
  filter::Tracker tr(limited, 1, gate);
  settle(tr, gate);
  for (int k = kSettle + 1; k <= 24; ++k) {
    ASSERT_FALSE(ref[static_cast<size_t>(k)]) << k;
    EXPECT_EQ(tr.observe(k, y.row(k).transpose(), wide).code == filter::StepCode::gated, false) << k;
  }
  EXPECT_EQ(tr.jumps(), 0);
}

TEST_F(JumpFixture, TheFactorAndTheLimitAreChecked) {
  EXPECT_EQ(filter::InnovationGate{}.jump_factor, filter::InnovationGate::kDefaultJumpFactor);
  EXPECT_EQ(filter::InnovationGate::for_period(0.05).jump_factor, filter::InnovationGate::kDefaultJumpFactor);
  EXPECT_EQ(filter::InnovationGate::on_caller_clock(0.05, 1e-4, 0.3, 1.0, 3.0).jump_factor, 3.0);
  EXPECT_EQ(filter::InnovationGate::off().jump_factor, 0.0);
  EXPECT_THROW(filter::Tracker(limited, 1, filter::InnovationGate{1e-4, 6, 1.0, -1.0}), Error);
  EXPECT_THROW(filter::Tracker(limited, 1, filter::InnovationGate{1e-4, 6, 1.0, NAN}), Error);
  EXPECT_THROW(filter::InnovationGate::for_period(0.05, 1e-4, 0.3, 1.0, 2e6), Error);
  filter::GpAdfModel m = model;
  EXPECT_THROW(m.set_observation_step_limit(Eigen::Vector2d(1.0, 1.0)), Error);
  EXPECT_THROW(m.set_observation_step_limit(Eigen::Vector3d(1.0, 0.0, 1.0)), Error);
  EXPECT_THROW(m.set_observation_step_limit(Eigen::Vector3d(1.0, NAN, 1.0)), Error);
  EXPECT_EQ(m.observation_step_limit().size(), 0);  // unchanged
  m.set_observation_step_limit(Eigen::VectorXd());   // empty: off
  EXPECT_EQ(m.observation_step_limit().size(), 0);
}
