// The innovation gate's phase-slip test (filter::PhaseSlip, InnovationGate::phase_slip;
// docs/filter.md "Phase slip"):
//  - the update's arithmetic against the closed form with explicit inverses, on an exactly
//    linear h: the best phase shift δ = bᵀS⁻¹r / bᵀS⁻¹b with b = Cov[π, s] / Var[s], what it
//    leaves, NIS⊥ = rᵀS⁻¹r − (bᵀS⁻¹r)² / bᵀS⁻¹b, and the update taken from the prediction
//    widened along the phase, P + q v vᵀ with v = P_{·s} / P_ss and q = δ² − 1 / bᵀS⁻¹b (the
//    linear conditioning formula from that prior); an innovation of the same NIS off the phase,
//    or a shift beyond the bound, is gated;
//  - the tracker on the small trained model and a shipped hand-over played at twice its speed:
//    with the test the observations outside the gate that a phase error explains are taken (each
//    one checked against the rule), without it they are gated; a gated observation breaks the
//    chain, so the next one outside the gate is not taken as a slip.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "filter/gp_reference.hpp"
#include "filter/linear_update.hpp"
#include "model/model_fixture.hpp"
#include "tandem/core/chi_square.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/filter/tracker.hpp"
#include "tandem/io/manifest.hpp"
#include "tandem/model/sequence_filter.hpp"

using namespace tandem;
using filter::PhaseSlip;
using filter::StepResult;

namespace {

struct LinearSlip : ::testing::Test {
  static constexpr int D = 4, F = 3, kPhase = 1;
  std::mt19937_64 rng{29};
  const filter::GpAdfModel model{std::make_shared<const gp::GpModel>(test::make_gp(10, D, D, 1)),
                                 std::make_shared<const gp::GpModel>(test::make_gp(10, D, F, 2))};
  filter::GpAdfWorkspace ws{model};
  test::Linear L{test::randn(F, D, rng), test::randn(F, 1, rng), Eigen::Vector3d(0.01, 0.02, 0.015)};
  Eigen::VectorXd m = test::randn(D, 1, rng);
  Eigen::MatrixXd P = phase_known(test::random_cov(D, 0.5, rng));
  Eigen::MatrixXd Spi = test::random_cov(F, 0.01, rng);
  // The closed form.
  Eigen::MatrixXd S = L.H * P * L.H.transpose() + Eigen::MatrixXd(L.rh.asDiagonal()) + Spi;
  Eigen::MatrixXd Si = S.inverse();
  Eigen::VectorXd b = L.H * P.col(kPhase) / P(kPhase, kPhase);  // Cov[π, s] / Var[s]
  PhaseSlip slip{kPhase, 6.0, 0.5};

  // The prediction knows its phase to a few hundredths (its row and column scaled by 0.05), so a
  // phase error of 0.3 lies far outside the gate.
  static Eigen::MatrixXd phase_known(Eigen::MatrixXd P) {
    P.row(kPhase) *= 0.05;
    P.col(kPhase) *= 0.05;
    return P;
  }
  Eigen::VectorXd observation(const Eigen::VectorXd& r) const { return L.H * m + L.b + r; }
  double nis(const Eigen::VectorXd& r) const { return r.dot(Si * r); }
  StepResult run(const Eigen::VectorXd& r, double gate, const PhaseSlip& s, Eigen::VectorXd& mo, Eigen::MatrixXd& Po) {
    mo = Eigen::VectorXd::Zero(D);
    Po = Eigen::MatrixXd::Zero(D, D);
    return test::linear_update(ws, L, m, P, observation(r), Spi, filter::ProgressiveUpdate{}, mo, Po, gate,
                               std::numeric_limits<double>::infinity(), s);
  }
};

}  // namespace

TEST_F(LinearSlip, AnInnovationAlongThePhaseIsTakenAtTheGateAsTheClosedFormSays) {
  // A phase error of 0.3 and a little else.
  const Eigen::VectorXd r = 0.3 * b + 0.02 * test::randn(F, 1, rng);
  const double q = nis(r), bSr = b.dot(Si * r), bSb = b.dot(Si * b);
  const double shift = bSr / bSb, perp = q - bSr * bSr / bSb;
  ASSERT_GT(q, 20.0);  // far outside a gate of q / 4
  ASSERT_LT(perp, slip.threshold);
  const double gate = q / 4.0;
  Eigen::VectorXd mo;
  Eigen::MatrixXd Po;
  const StepResult res = run(r, gate, slip, mo, Po);
  ASSERT_TRUE(res.ok()) << static_cast<int>(res.code);
  EXPECT_TRUE(res.phase_slip);
  EXPECT_NEAR(res.nis, q, 1e-9 * q);
  EXPECT_NEAR(res.slip_shift, shift, 1e-9);
  EXPECT_NEAR(res.slip_nis, perp, 1e-9 * q);
  EXPECT_NEAR(shift, 0.3, 0.05);
  // The prior widened along the phase's regression line, then the conditioning formula with
  // explicit inverses. Under it the NIS is NIS⊥ + 1, inside the gate: no inflation.
  const double var = shift * shift - 1.0 / bSb;
  EXPECT_NEAR(res.slip_var, var, 1e-9 * var);
  const Eigen::VectorXd v = P.col(kPhase) / P(kPhase, kPhase);
  const Eigen::MatrixXd Pw = P + var * v * v.transpose();
  const Eigen::MatrixXd Sw = L.H * Pw * L.H.transpose() + Eigen::MatrixXd(L.rh.asDiagonal()) + Spi;
  EXPECT_NEAR(r.dot(Sw.inverse() * r), perp + 1.0, 1e-8 * q);
  EXPECT_EQ(res.inflation, 1.0);
  const Eigen::MatrixXd K = Pw * L.H.transpose() * Sw.inverse();
  EXPECT_LE((mo - (m + K * r)).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LE((Po - (Pw - K * Sw * K.transpose())).cwiseAbs().maxCoeff(), 1e-10);
  // The phase moved by most of the shift; the plain update at the gate would have moved it less.
  EXPECT_GT(mo(kPhase) - m(kPhase), 0.5 * shift);
  // Inside the gate the test changes nothing: the plain update, no slip.
  Eigen::VectorXd m1;
  Eigen::MatrixXd P1;
  const StepResult in = run(r, 2.0 * q, slip, m1, P1);
  ASSERT_TRUE(in.ok());
  EXPECT_FALSE(in.phase_slip);
  EXPECT_EQ(in.inflation, 1.0);
  const Eigen::MatrixXd K1 = P * L.H.transpose() * Si;
  EXPECT_LE((m1 - (m + K1 * r)).cwiseAbs().maxCoeff(), 1e-10);
}

TEST_F(LinearSlip, AnInnovationOffThePhaseOrBeyondTheShiftIsGated) {
  const Eigen::VectorXd along = 0.3 * b;
  const double q = nis(along);
  // The same NIS, S⁻¹-orthogonal to b: no phase error explains any of it.
  Eigen::VectorXd off = test::randn(F, 1, rng);
  off -= b * (b.dot(Si * off) / b.dot(Si * b));
  off *= std::sqrt(q / nis(off));
  ASSERT_NEAR(b.dot(Si * off), 0.0, 1e-9);
  Eigen::VectorXd mo;
  Eigen::MatrixXd Po;
  const StepResult r_off = run(off, q / 4.0, slip, mo, Po);
  EXPECT_EQ(r_off.code, filter::StepCode::gated);
  EXPECT_FALSE(r_off.phase_slip);
  EXPECT_NEAR(r_off.slip_nis, q, 1e-9 * q);
  EXPECT_NEAR(r_off.slip_shift, 0.0, 1e-9);
  EXPECT_TRUE(mo.isZero(0.0));  // untouched
  // A phase error beyond the bound: gated, though NIS⊥ = 0.
  const StepResult r_far = run(0.7 * b, nis(0.7 * b) / 4.0, slip, mo, Po);
  EXPECT_EQ(r_far.code, filter::StepCode::gated);
  EXPECT_NEAR(r_far.slip_shift, 0.7, 1e-9);
  EXPECT_NEAR(r_far.slip_nis, 0.0, 1e-9 * q);
  // The test off: gated, and not computed.
  const StepResult r_none = run(along, q / 4.0, PhaseSlip{}, mo, Po);
  EXPECT_EQ(r_none.code, filter::StepCode::gated);
  EXPECT_TRUE(std::isnan(r_none.slip_shift));
}

namespace {

// The small model's first task and its first shipped human at twice the speed: row k of the
// recording's 2k at the model's period.
struct FastPerson : ::testing::Test {
  const model::Bundle& bundle = test::small_bundle();
  const model::TaskModel& task = bundle.tasks[0];
  Eigen::MatrixXd obs = twice_as_fast();
  Eigen::MatrixXd Spi = Eigen::MatrixXd::Zero(3, 3);

  Eigen::MatrixXd twice_as_fast() const {
    const io::Manifest man = io::load_manifest(test::synthetic_manifest());
    const Eigen::MatrixXd y = model::resample(io::load_task(man, 0).human[0], bundle.period);
    Eigen::MatrixXd fast((y.rows() + 1) / 2, y.cols());
    for (Eigen::Index k = 0; k < fast.rows(); ++k) fast.row(k) = y.row(2 * k);
    return fast;
  }
  // Runs the rows from k = 1 (the belief at step 0 is the task's initial one); per step the
  // result and the threshold it was tested against.
  std::vector<StepResult> run(filter::Tracker& tr, const Eigen::MatrixXd& y, std::vector<double>* thr = nullptr) const {
    tr.reset(task.initial_mean, task.initial_cov);
    std::vector<StepResult> out(static_cast<size_t>(y.rows()));
    for (Eigen::Index k = 1; k < y.rows(); ++k) {
      if (thr != nullptr) thr->push_back(tr.threshold_for(k));
      out[static_cast<size_t>(k)] = tr.observe(k, y.row(k).transpose(), Spi);
    }
    return out;
  }
};

}  // namespace

TEST_F(FastPerson, ObservationsAlongThePhaseAreTakenByTheRuleAndAGatedGlitchBreaksTheChainUnlessItJumped) {
  ASSERT_GE(task.filter->phase_index(), 0);
  const filter::InnovationGate with = task.gate(bundle.period);
  filter::InnovationGate without = with;
  without.phase_slip = 0.0;
  filter::Tracker tr_off(*task.filter, 1, without), tr(*task.filter, 1, with);
  ASSERT_TRUE(tr.phase_slip_on());
  ASSERT_FALSE(tr_off.phase_slip_on());
  run(tr_off, obs);
  ASSERT_GT(tr_off.gated(), 0) << "the fast person must leave the gate for the case to mean something";
  EXPECT_EQ(tr_off.slips(), 0);

  std::vector<double> thr;
  const std::vector<StepResult> res = run(tr, obs, &thr);
  EXPECT_GT(tr.slips(), 0);
  EXPECT_LT(tr.gated(), tr_off.gated());
  const int F = task.filter->obs_dim();
  const double perp = chi_square_quantile_upper(with.false_alarm, F - 1) / chi_square_quantile_upper(with.false_alarm, F);
  long slips = 0;
  int first = -1;  // the first slip after an observation taken inside the gate
  for (size_t k = 1; k < res.size(); ++k) {
    const StepResult& r = res[k];
    if (!r.phase_slip) continue;
    ++slips;
    ASSERT_TRUE(r.ok());
    EXPECT_GT(r.nis, thr[k - 1]) << k;
    EXPECT_LE(std::abs(r.slip_shift), with.phase_slip) << k;
    EXPECT_LE(r.slip_nis, thr[k - 1] * perp * (1 + 1e-12)) << k;
    EXPECT_GE(r.inflation, 1.0) << k;
    EXPECT_GE(r.slip_var, 0.0) << k;
    EXPECT_TRUE(res[k - 1].ok()) << k << ": a slip follows an accepted observation";
    if (first < 0 && k >= 2 && res[k - 1].ok() && !res[k - 1].phase_slip) first = static_cast<int>(k);
  }
  EXPECT_EQ(slips, tr.slips());
  ASSERT_GE(first, 2) << "a slip after an observation inside the gate is needed for the chain case";

  // The observation before that slip replaced by a glitch; the next observation (step `first`)
  // is then tested from the tracker's prediction, which filter::update with the slip test,
  // called here by hand, reproduces.
  //  - A glitch the innovation test gated counts as observed (the gap stays 1: the threshold is
  //    one step's) and breaks the chain: the slip the update would take is refused, gated.
  //  - A glitch the jump test gated counts as a dropout: the threshold is two steps' (the gap
  //    since the last accepted observation), the chain runs over it, and the observation, which
  //    ends the jump, is taken as the update says (inside the wider gate, or as a slip).
  for (const bool jump : {false, true}) {
    SCOPED_TRACE(jump ? "a glitch the jump test gates" : "a glitch the innovation test gates");
    // The same glitch, 0.12 on z; for the innovation test alone, the jump test's bound raised
    // out of its reach.
    filter::InnovationGate gate = with;
    if (!jump) gate.jump_factor = 1e3;
    Eigen::MatrixXd y = obs;
    y(first - 1, 2) += 0.12;
    filter::Tracker tg(*task.filter, 1, gate);
    tg.reset(task.initial_mean, task.initial_cov);
    double one_step = 0.0;
    for (Eigen::Index j = 1; j < first; ++j) {
      if (j == first - 1) one_step = tg.threshold_for(j);
      const StepResult r = tg.observe(j, y.row(j).transpose(), Spi);
      ASSERT_TRUE(r.ok() || j == first - 1) << j;
      if (j == first - 1) {
        ASSERT_EQ(r.code, filter::StepCode::gated) << "the glitch must be gated for the case to mean something";
      }
    }
    ASSERT_EQ(tg.jumps(), jump ? 1 : 0);
    ASSERT_TRUE(tg.prepare().ok());
    const double t = tg.threshold_for(first);
    EXPECT_DOUBLE_EQ(t, (jump ? 2.0 : 1.0) * one_step);
    filter::GpAdfWorkspace ws(*task.filter);
    Eigen::VectorXd mo(tg.mean().size());
    Eigen::MatrixXd Po(tg.cov().rows(), tg.cov().cols());
    const StepResult by_hand = filter::update(*task.filter, ws, tg.prediction_mean(), tg.prediction_cov(),
                                              y.row(first).transpose(), Spi, mo, Po, t,
                                              std::numeric_limits<double>::infinity(),
                                              PhaseSlip{task.filter->phase_index(), t * perp, with.phase_slip});
    ASSERT_TRUE(by_hand.ok()) << "the update must take it for the case to mean something";
    if (!jump) {
      ASSERT_TRUE(by_hand.phase_slip) << "the update must take it as a slip for the case to mean something";
    }
    std::printf("fast person, %s: the next observation NIS %.3g, threshold %.3g, taken as a slip %d\n",
                jump ? "after a jump" : "after an innovation-gated glitch", by_hand.nis, t, by_hand.phase_slip ? 1 : 0);
    const long slips_before = tg.slips();
    const StepResult r = tg.observe(first, y.row(first).transpose(), Spi);
    EXPECT_EQ(r.nis, by_hand.nis);
    if (jump) {
      EXPECT_EQ(r.code, by_hand.code);
      EXPECT_EQ(r.phase_slip, by_hand.phase_slip);
      for (Eigen::Index d = 0; d < mo.size(); ++d) EXPECT_EQ(tg.mean()(d), mo(d)) << d;
      EXPECT_EQ(tg.slips(), slips_before + (by_hand.phase_slip ? 1 : 0));
    } else {
      EXPECT_EQ(r.code, filter::StepCode::gated);
      EXPECT_FALSE(r.phase_slip);
      EXPECT_EQ(tg.slips(), slips_before);
    }
  }
}
