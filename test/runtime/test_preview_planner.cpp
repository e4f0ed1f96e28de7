// The look-ahead preview (runtime::PreviewPlanner) against independent references: its points
// are the daemon's hold between the model's own predictions (filter::lookahead of the target's
// belief, interpolated at α₀ + (j+1) T / T_model); within the current model period they are the
// targets the control loop itself publishes next when no pose comes; every point is inside the
// URDF limits and at most one period's velocity from the one before; it takes one prediction per
// tick and is due at its rate; it is abandoned on a new person.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tandem/core/error.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/runtime/preview_planner.hpp"
#include "runtime/loop_fixture.hpp"

using namespace tandem;
using namespace tandem::runtime;

namespace {

constexpr double kLoop = 0.004;

// Runs the planner after each of the loop's targets until a preview comes (at most `ticks`).
bool run_until_preview(PreviewPlanner& pp, ControlLoop& loop, double& t, TargetSample& out, PreviewSample& pv,
                       TargetSample& origin, int ticks) {
  for (int i = 0; i < ticks; ++i) {
    loop.emit(t, out);
    if (i == 0) origin = out;
    loop.prepare();
    if (pp.tick(t, loop, out, pv)) return true;
    t += kLoop;
  }
  return false;
}

}  // namespace

TEST(PreviewPlanner, PointsAreTheHoldBetweenTheModelsPredictions) {
  const double Tm = 0.011;  // the model's period: not a multiple of the loop's, so points interpolate
  const model::Bundle b = test::loop_bundle(Tm);
  const validate::Validator v = test::loop_validator(kLoop, std::numeric_limits<double>::infinity());
  ControlLoop loop(b, 0, v, test::loop_options());
  const int K = 40;
  PreviewPlanner pp(b, v, kLoop, PreviewOptions{K, 10.0});
  const Eigen::MatrixXd obs = test::loop_observations(30);
  TargetSample out, origin;
  double t = 0.0;
  for (int k = 0; k < 20; ++k, t += kLoop) {  // a person seen at every loop period
    const PoseSample p = test::pose_at(obs, k);
    loop.ingest(t, &p, 1);
    loop.emit(t, out);
    loop.prepare();
  }
  // Two more targets without a pose: the hold has moved on (α₀ > 0) when the preview starts.
  loop.emit(t, out);
  t += kLoop;
  // The reference from the belief of the origin target: filter::lookahead, then the hold.
  const Eigen::VectorXd m = loop.tracker().mean();
  const Eigen::MatrixXd P = loop.tracker().cov();
  PreviewSample pv;
  ASSERT_TRUE(run_until_preview(pp, loop, t, out, pv, origin, 60));
  EXPECT_EQ(pv.points, K);
  EXPECT_EQ(pv.period_s, kLoop);
  EXPECT_EQ(pv.target_seq, origin.seq);
  const int S = static_cast<int>(std::ceil(2 * kLoop / Tm + K * kLoop / Tm)) + 1;
  const filter::GpAdfModel& fm = *b.tasks[0].filter;
  filter::GpAdfWorkspace ws(fm);
  Eigen::MatrixXd means(7, S + 1), covs(7, (S + 1) * 7);
  ASSERT_TRUE(filter::lookahead(fm, ws, m, P, means, covs).ok());
  const double a0 = 2.0 * kLoop / Tm;  // the origin target was the second after the last step
  double worst = 0.0;
  for (int j = 0; j < K; ++j) {
    const double a = a0 + (j + 1) * kLoop / Tm;
    const int s = static_cast<int>(std::floor(a));
    const double f = a - s;
    for (int q = 0; q < 7; ++q) {
      const double lo = s == 0 ? m(q) : means(q, s - 1), hi = means(q, s);
      const double slo = std::sqrt(s == 0 ? P(q, q) : covs(q, (s - 1) * 7 + q)), shi = std::sqrt(covs(q, s * 7 + q));
      const int i = loop.driven_joints()[static_cast<std::size_t>(q)];
      worst = std::max(worst, std::abs(pv.position[j][i] - (lo + f * (hi - lo))));
      EXPECT_NEAR(pv.position[j][i], lo + f * (hi - lo), 1e-12) << "point " << j << " joint " << q;
      EXPECT_NEAR(pv.sigma[j][i], slo + f * (shi - slo), 1e-12) << "point " << j << " joint " << q;
      EXPECT_EQ(pv.limit_flags[j][i], 0);
    }
    for (int i = 7; i < 14; ++i) {
      EXPECT_EQ(pv.position[j][i], v.rest()(i));  // not driven: the target's rest, σ 0
      EXPECT_EQ(pv.sigma[j][i], 0.0);
    }
  }
  std::printf("preview: %d points over %d model steps, worst |diff| from the reference %.2e\n", K, S, worst);
}

// Within the current model period the preview's points are the loop's own next targets.
TEST(PreviewPlanner, WithinTheModelPeriodItIsTheLoopsNextTargets) {
  const double Tm = 0.05;  // 12.5 loop periods per model step
  const model::Bundle b = test::loop_bundle(Tm);
  const validate::Validator v = test::loop_validator(kLoop);  // the acceleration limit on
  ControlLoopOptions o = test::loop_options();
  o.tracking.predict_after_s = 1.0;  // no predict-only step in this test's horizon
  o.tracking.lost_after_s = 2.0;
  ControlLoop loop(b, 0, v, o);
  PreviewPlanner pp(b, v, kLoop, PreviewOptions{25, 5.0});  // one preview in this test
  const Eigen::MatrixXd obs = test::loop_observations(10);
  TargetSample out;
  double t = 0.0;
  for (int k = 0; k < 6; ++k) {  // poses at the model period
    const PoseSample p = test::pose_at(obs, k);
    loop.ingest(t, &p, 1);
    for (int c = 0; c < 12; ++c, t += kLoop) {
      loop.emit(t, out);
      loop.prepare();
    }
  }
  const PoseSample p = test::pose_at(obs, 6);
  loop.ingest(t, &p, 1);
  loop.emit(t, out);  // the target right after the pose: α = 0
  loop.prepare();
  PreviewSample pv;
  EXPECT_FALSE(pp.tick(t, loop, out, pv));  // started
  const TargetSample origin = out;
  // The loop goes on without a pose; the planner ticks once per target as in the daemon.
  std::vector<TargetSample> next;
  bool done = false;
  for (int c = 0; c < 12; ++c) {
    t += kLoop;
    loop.emit(t, out);
    loop.prepare();
    next.push_back(out);
    done = pp.tick(t, loop, out, pv) || done;
  }
  ASSERT_TRUE(done);
  EXPECT_EQ(pv.target_seq, origin.seq);
  EXPECT_EQ(pp.made(), 1);
  // Points 0 … 11: α = (j+1)·0.08 < 1, the loop's targets of the same cycles.
  for (int j = 0; j < 12; ++j)
    for (int i = 0; i < 14; ++i) EXPECT_NEAR(pv.position[j][i], next[static_cast<std::size_t>(j)].position[i], 1e-12);
  // Every point within the limits and a period's velocity of the one before (from the origin).
  const double* prev = origin.position;
  for (int j = 0; j < pv.points; ++j) {
    for (int i = 0; i < 14; ++i) {
      ASSERT_TRUE(std::isfinite(pv.position[j][i]) && std::isfinite(pv.sigma[j][i]));
      EXPECT_GE(pv.position[j][i], v.lower()(i));
      EXPECT_LE(pv.position[j][i], v.upper()(i));
      EXPECT_LE(std::abs(pv.position[j][i] - prev[i]), v.max_velocity()(i) * kLoop * (1 + 1e-12));
    }
    prev = pv.position[j];
  }
}

// Due at its rate, one prediction per tick, abandoned on a new person; options checked.
TEST(PreviewPlanner, RateTicksAndCancel) {
  const model::Bundle b = test::loop_bundle(0.02);
  const validate::Validator v = test::loop_validator(kLoop);
  ControlLoop loop(b, 0, v, test::loop_options());
  PreviewPlanner pp(b, v, kLoop, PreviewOptions{50, 10.0});  // 50 points: 10 model steps (+1)
  EXPECT_EQ(pp.max_steps(), 11);
  const Eigen::MatrixXd obs = test::loop_observations(400);
  TargetSample out;
  PreviewSample pv;
  int made = 0, first_tick = -1, first_made = -1;
  for (int c = 0; c < 300; ++c) {
    const double t = kLoop * c;
    const PoseSample p = test::pose_at(obs, c);
    loop.ingest(t, &p, 1);
    loop.emit(t, out);
    loop.prepare();
    if (pp.tick(t, loop, out, pv)) {
      ++made;
      if (first_made < 0) first_made = c;
    }
    if (first_tick < 0) first_tick = c;
  }
  // 1.2 s at 10 Hz: 12 previews; each takes its start tick and 10 or 11 predictions.
  EXPECT_GE(made, 11);
  EXPECT_LE(made, 12);
  EXPECT_GE(first_made - first_tick, 10);
  EXPECT_LE(first_made - first_tick, 11);
  EXPECT_EQ(pp.failed(), 0);
  // A new person while a preview is in progress: abandoned, none finished from the old belief.
  const std::int64_t before = pp.made();
  const PoseSample p = test::pose_at(obs, 300);
  loop.ingest(1.3, &p, 1);
  loop.emit(1.3, out);
  ASSERT_FALSE(pp.tick(1.3, loop, out, pv));  // starts one
  loop.reset();
  for (int c = 1; c < 20; ++c) EXPECT_FALSE(pp.tick(1.3 + kLoop * c, loop, out, pv));
  EXPECT_EQ(pp.made(), before);
  EXPECT_THROW(PreviewPlanner(b, v, kLoop, PreviewOptions{kMaxPreviewPoints + 1, 10.0}), tandem::Error);
  EXPECT_THROW(PreviewPlanner(b, v, kLoop, PreviewOptions{10, 0.0}), tandem::Error);
  // Off: never a preview.
  PreviewPlanner off(b, v, kLoop, PreviewOptions{});
  EXPECT_FALSE(off.tick(2.0, loop, out, pv));
}
