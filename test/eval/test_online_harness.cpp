// The online comparison protocol (issue 8, letters): metrics against hand-computed values for
// scripted predictors, and the iProMP baseline on the a/b letter pairs (human 'b' → robot 'a').
// Speed profiles within one motion (issue 16): the warped episode's progress against closed
// forms and an independent ODE integration, and the true-progress reference's time map.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <vector>

#include "tandem/core/error.hpp"
#include "tandem/eval/online_harness.hpp"
#include "tandem/eval/promp_predictor.hpp"
#include "tandem/eval/true_phase_predictor.hpp"
#include "test_util.hpp"

using namespace tandem::eval;

namespace {

// Commands truth + offset with a given sd; counts observations.
class Scripted : public OnlinePredictor {
 public:
  Scripted(const Episode& e, double offset, double sd) : e_(e), off_(offset), sd_(sd) {}
  std::string name() const override { return "scripted"; }
  void reset(double) override { k_ = 0; }
  bool observe(double, const Eigen::Ref<const Eigen::VectorXd>& y,
               const Eigen::Ref<const Eigen::VectorXd>& var) override {
    ++observed;
    last_y = y;
    last_var = var;
    return true;
  }
  void command(double, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd) override {
    mean = e_.robot.row(k_).transpose().array() + off_;
    sd.setConstant(sd_);
    ++k_;
  }
  int observed = 0;
  Eigen::VectorXd last_y, last_var;

 private:
  const Episode& e_;
  double off_, sd_;
  int k_ = 0;
};

Episode ramp_episode(int T) {
  Episode e;
  e.source = "ramp";
  e.time = Eigen::VectorXd::LinSpaced(T, 0.0, T - 1.0);
  e.human = e.time;
  e.robot.resize(T, 2);
  e.robot.col(0) = 0.1 * e.time;
  e.robot.col(1) = 0.01 * e.time.array().square().matrix();  // constant second difference
  return e;
}

}  // namespace

TEST(OnlineHarness, MetricsMatchHandComputedValues) {
  const Episode e = ramp_episode(20);
  OnlineProtocol proto;
  proto.stride = 5;
  Scripted s(e, 0.3, 0.2);  // |err| = 0.3 > 1.96·0.2 = 0.392? no: 0.3 < 0.392, covered
  const OnlineMetrics m = run_online(s, {e}, proto);
  EXPECT_EQ(s.observed, 4);  // k = 0, 5, 10, 15
  EXPECT_NEAR(m.rmse, 0.3, 1e-12);
  EXPECT_NEAR(m.coverage, 1.0, 0.0);
  // Largest step: truth row k − row k−1 = (0.1, 0.01(2k−1)), largest at k = 19.
  const double j = std::hypot(0.1, 0.01 * 37);
  EXPECT_NEAR(m.truth_max_jump, j, 1e-12);
  EXPECT_NEAR(m.max_jump, j, 1e-12);  // a constant offset does not jump
  EXPECT_NEAR(m.truth_mean_sq_jerk, 0.0, 1e-20);  // quadratic: third difference 0
  const double nll1 = 0.5 * std::log(2 * M_PI) + std::log(0.2) + 0.5 * 0.09 / 0.04;
  EXPECT_NEAR(m.nll, 2 * nll1, 1e-12);
  Scripted wide(e, 0.5, 0.2);  // 0.5 > 0.392: never covered
  EXPECT_NEAR(run_online(wide, {e}, proto).coverage, 0.0, 0.0);
  proto.stride = 0;
  EXPECT_THROW(run_online(s, {e}, proto), tandem::Error);
}

TEST(OnlineHarness, DropsAndNoiseAreSeededAndToldToTheMethod) {
  const Episode e = ramp_episode(2000);
  OnlineProtocol proto;
  proto.drop_fraction = 0.1;
  proto.noise_sd = Eigen::VectorXd::Constant(1, 0.5);
  proto.seed = 7;
  Scripted a(e, 0.0, 1.0), b(e, 0.0, 1.0);
  run_online(a, {e}, proto);
  run_online(b, {e}, proto);
  EXPECT_EQ(a.observed, b.observed);               // the same drops for every method
  EXPECT_NEAR(a.observed, 1800, 3 * std::sqrt(2000 * 0.1 * 0.9));  // binomial, 3 sd
  EXPECT_DOUBLE_EQ(a.last_y(0), b.last_y(0));       // the same noise draws
  EXPECT_NEAR(a.last_var(0), 0.25, 0.0);
  EXPECT_GT(std::abs(a.last_y(0) - e.human(1999, 0)), 0.0);
  proto.drop_fraction = 1.0;
  EXPECT_THROW(run_online(a, {e}, proto), tandem::Error);
  proto.drop_fraction = 0.0;
  proto.noise_sd = Eigen::VectorXd::Constant(2, 0.5);  // wrong dimension
  EXPECT_THROW(run_online(a, {e}, proto), tandem::Error);
}

TEST(OnlineHarness, WarpResamplesHumanAndRobotAlike) {
  const Episode e = ramp_episode(101);  // robot (0.1 t, 0.01 t²), t = 0 … 100
  const Episode fast = warp_episode(e, 2.0), slow = warp_episode(e, 0.5);
  EXPECT_EQ(fast.samples(), 51);
  EXPECT_EQ(slow.samples(), 201);
  for (int k = 0; k < slow.samples(); ++k) {
    const double t = 0.5 * k;  // original time
    EXPECT_NEAR(slow.human(k, 0), t, 1e-12);
    EXPECT_NEAR(slow.robot(k, 0), 0.1 * t, 1e-12);
    // Linear interpolation of t² between integers: exact at integers, + ¼·0.01 at halves.
    EXPECT_NEAR(slow.robot(k, 1), 0.01 * (t * t + (k % 2 ? 0.25 : 0.0)), 1e-12);
  }
  for (int k = 0; k < fast.samples(); ++k) EXPECT_NEAR(fast.robot(k, 1), 0.01 * 4.0 * k * k, 1e-12);
  EXPECT_THROW(warp_episode(e, 0.0), tandem::Error);
}

TEST(OnlineHarness, IpprompOnTheLetterPairs) {
  const std::string root = tandem::test::shared_data_dir();
  if (root.empty()) GTEST_SKIP() << "../shared/data is absent: skipping the a/b letter pairs";
  const std::string dir = root + "/thejose5_letters/a_b_pairs";
  // Human = 'b' (observed), robot = 'a' (inferred); time in samples (the rate is undocumented).
  const std::vector<Episode> train = load_episodes(letter_pair_files(dir, 1, 40), {"b_x", "b_y"}, {"a_x", "a_y"});
  const std::vector<Episode> test = load_episodes(letter_pair_files(dir, 41, 50), {"b_x", "b_y"}, {"a_x", "a_y"});
  std::vector<tandem::io::Demonstration> human, robot;
  for (const Episode& e : train) {
    tandem::io::Demonstration h, r;
    h.source = r.source = e.source;
    h.dofs = {"b_x", "b_y"};
    r.dofs = {"a_x", "a_y"};
    h.time = r.time = e.time;
    h.position = e.human;
    r.position = e.robot;
    human.push_back(h);
    robot.push_back(r);
  }
  auto model = std::make_shared<const tandem::eval::Promp>(tandem::eval::Promp::fit(human, robot));
  // Issue 8's reference: a phase-known iProMP-style ProMP (15 basis functions per DoF).
  const double ref_rmse[3] = {0.039, 0.049, 0.079};
  const int strides[3] = {1, 5, 25};
  for (bool known : {true, false}) {
    PrompPredictor p(model, {}, known);
    for (int i = 0; i < 3; ++i) {
      OnlineProtocol proto;
      proto.stride = strides[i];
      const OnlineMetrics m = run_online(p, test, proto);
      std::printf(
          "[iProMP letters] %-24s every %2d: RMSE %.4f  max jump %.4f (truth %.4f)  coverage %.3f  "
          "NLL %.3f  jerk %.3g (truth %.3g)  %.1f us/step\n",
          p.name().c_str(), strides[i], m.rmse, m.max_jump, m.truth_max_jump, m.coverage, m.nll,
          m.mean_sq_jerk, m.truth_mean_sq_jerk, 1e6 * m.step_seconds_mean);
      EXPECT_NEAR(m.truth_max_jump, 0.0699, 5e-4);
      if (known) {
        // A fair baseline: no worse than the reference by more than 30 %.
        EXPECT_LT(m.rmse, 1.3 * ref_rmse[i]) << "stride " << strides[i];
        EXPECT_GT(m.coverage, 0.80);
      } else {
        EXPECT_LT(m.rmse, 2.0 * ref_rmse[i]) << "stride " << strides[i];
      }
    }
  }

  // Time warp (issue 8 b), human seen at every 5th sample: errors against the equally warped
  // ground truth. The default scaling grid spans the demonstrations' range (± 10 %) as in Maeda
  // 2017, which 0.5× and 2× leave; a grid over 0.4 … 2.5 is run beside it.
  tandem::eval::PrompOnlineOptions wide;
  wide.grid = 61;
  wide.min_scaling = 0.4;
  wide.max_scaling = 2.5;
  OnlineProtocol every5;
  every5.stride = 5;
  double rmse_1x_wide = 0.0, rmse_2x_wide = 0.0;
  for (double speed : {0.5, 0.75, 1.0, 1.5, 2.0}) {
    std::vector<Episode> warped;
    for (const Episode& e : test) warped.push_back(warp_episode(e, speed));
    PrompPredictor known(model, {}, true), est(model, {}, false), est_wide(model, wide, false);
    const OnlineMetrics mk = run_online(known, warped, every5);
    const OnlineMetrics me = run_online(est, warped, every5);
    const OnlineMetrics mw = run_online(est_wide, warped, every5);
    std::printf("[iProMP warp] speed %.2f×, every 5: RMSE phase known %.4f | estimated, default grid %.4f"
                " | estimated, grid 0.4–2.5 %.4f (max jump %.3f, coverage %.3f)\n",
                speed, mk.rmse, me.rmse, mw.rmse, mw.max_jump, mw.coverage);
    if (speed == 1.0) rmse_1x_wide = mw.rmse;
    if (speed == 2.0) rmse_2x_wide = mw.rmse;
    EXPECT_LT(mk.rmse, 1.3 * ref_rmse[1]);  // a known phase does not care about the speed
  }
  EXPECT_LT(rmse_2x_wide, 3.0 * rmse_1x_wide);

  // Dropouts and sensor noise (issue 8 d), every sample due, phase estimated (default grid).
  // "The demonstration's noise" is σ_H of the ProMP fit (pooled ridge residual per human DoF).
  const Eigen::VectorXd sigma_h = model->noise_var().head(2).cwiseSqrt();
  std::printf("[iProMP letters] human noise of the demonstrations σ_H = (%.4f, %.4f)\n", sigma_h(0), sigma_h(1));
  for (int variant = 0; variant < 3; ++variant) {
    OnlineProtocol proto;
    const char* label = "10 % dropped";
    if (variant == 0) proto.drop_fraction = 0.1;
    if (variant == 1) proto.noise_sd = sigma_h, label = "noise 1× σ_H";
    if (variant == 2) proto.noise_sd = 3.0 * sigma_h, label = "noise 3× σ_H";
    PrompPredictor est(model, {}, false);
    const OnlineMetrics m = run_online(est, test, proto);
    std::printf("[iProMP degraded] %-13s: RMSE %.4f  max jump %.4f  coverage %.3f  NLL %.3f\n", label,
                m.rmse, m.max_jump, m.coverage, m.nll);
    EXPECT_LT(m.rmse, 0.15);
  }
}

namespace {

// Progress s(t) by classical RK4 on ds/dt = v(s) / D with n steps per unit of time (a
// different method from warp_episode's quadrature of the inverse).
double rk4_progress(const std::function<double(double)>& v, double D, double t, int n) {
  double s = 0.0;
  const int steps = static_cast<int>(std::ceil(t * n));
  const double h = t / std::max(steps, 1);
  auto f = [&](double x) { return v(std::min(std::max(x, 0.0), 1.0)) / D; };
  for (int i = 0; i < steps; ++i) {
    const double k1 = f(s), k2 = f(s + 0.5 * h * k1), k3 = f(s + 0.5 * h * k2), k4 = f(s + h * k3);
    s += h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return std::min(s, 1.0);
}

}  // namespace

TEST(SpeedProfile, ConstantProfileIsTheConstantWarp) {
  const Episode e = ramp_episode(101);
  for (double v : {0.4, 0.5, 1.0, 2.0, 3.0}) {
    const Episode a = warp_episode(e, v), b = warp_episode(e, SpeedProfile::constant(v));
    ASSERT_EQ(a.samples(), b.samples()) << v;
    EXPECT_LT((a.phase - b.phase).cwiseAbs().maxCoeff(), 1e-12) << v;
    EXPECT_LT((a.robot - b.robot).cwiseAbs().maxCoeff(), 1e-9) << v;
    EXPECT_DOUBLE_EQ(b.phase_duration, 100.0);
  }
}

TEST(SpeedProfile, RampMatchesItsClosedForm) {
  // v(s) = a + (b − a) s: t(s) = D ln(v(s)/a) / (b − a), so s(t) = a (exp((b − a) t / D) − 1) / (b − a),
  // and the whole motion takes D ln(b/a) / (b − a).
  const Episode e = ramp_episode(201);
  const double a = 0.5, b = 2.0, D = 200.0;
  const Episode w = warp_episode(e, SpeedProfile::ramp(a, b));
  EXPECT_EQ(w.samples(), std::lround(D * std::log(b / a) / (b - a)) + 1);
  for (int k = 0; k + 1 < w.samples(); ++k) {
    const double s = a * (std::exp((b - a) * w.time(k) / D) - 1.0) / (b - a);
    EXPECT_NEAR(w.phase(k), std::min(s, 1.0), 1e-6) << k;
    EXPECT_NEAR(w.human(k, 0), D * w.phase(k), 1e-9);  // human = recorded time, interpolated
  }
  EXPECT_DOUBLE_EQ(w.phase(w.samples() - 1), 1.0);
}

TEST(SpeedProfile, SinusoidMatchesAnIndependentIntegration) {
  // ∫₀¹ ds / (1 + a sin 2πs) = 1 / √(1 − a²): the motion takes D / √(1 − a²).
  const Episode e = ramp_episode(151);
  const double D = 150.0;
  for (double amp : {0.5, -0.3}) {
    const SpeedProfile p = SpeedProfile::sinusoid(amp);
    const Episode w = warp_episode(e, p);
    EXPECT_EQ(w.samples(), std::lround(D / std::sqrt(1 - amp * amp)) + 1) << amp;
    for (int k = 0; k < w.samples(); k += 7)
      EXPECT_NEAR(w.phase(k), rk4_progress(p.speed, D, w.time(k), 64), 1e-6) << amp << " k " << k;
    for (int k = 1; k < w.samples(); ++k) EXPECT_GT(w.phase(k), w.phase(k - 1));
  }
}

TEST(SpeedProfile, HesitationStopsThenGoesOnAtTheSameSpeed) {
  const Episode e = ramp_episode(101);  // D = 100
  const Episode w = warp_episode(e, SpeedProfile::hesitation(0.5, 0.2));
  ASSERT_EQ(w.samples(), 121);  // 100 + 20 of stop
  for (int k = 0; k < w.samples(); ++k) {
    const double t = w.time(k);
    const double s = t <= 50 ? t / 100 : t <= 70 ? 0.5 : (t - 20) / 100;
    EXPECT_NEAR(w.phase(k), s, 1e-9) << k;
    EXPECT_NEAR(w.robot(k, 0), 0.1 * 100 * s, 1e-9);
  }
}

TEST(SpeedProfile, BadProfilesAreRefused) {
  const Episode e = ramp_episode(11);
  EXPECT_THROW(warp_episode(e, SpeedProfile::constant(0.0)), tandem::Error);
  EXPECT_THROW(warp_episode(e, SpeedProfile::ramp(1.0, -1.0)), tandem::Error);  // negative at the end
  SpeedProfile p = SpeedProfile::hesitation(0.5, -0.1);
  EXPECT_THROW(warp_episode(e, p), tandem::Error);
  p = SpeedProfile::constant(1.0);
  p.speed = [](double) { return std::nan(""); };
  EXPECT_THROW(warp_episode(e, p), tandem::Error);
  EXPECT_THROW(warp_episode(e, SpeedProfile::constant(100.0)), tandem::Error);  // one sample left
}

namespace {

// Records the times it is given; commands the time as its mean.
class TimeRecorder : public OnlinePredictor {
 public:
  std::string name() const override { return "recorder"; }
  void reset(double d) override { duration = d; }
  bool observe(double t, const Eigen::Ref<const Eigen::VectorXd>&, const Eigen::Ref<const Eigen::VectorXd>&) override {
    observed.push_back(t);
    return true;
  }
  void command(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd) override {
    mean.setConstant(t);
    sd.setConstant(1.0);
  }
  double duration = 0.0;
  std::vector<double> observed;
};

}  // namespace

TEST(SpeedProfile, TrueProgressReferenceSeesTheRecordedTime) {
  const Episode e = ramp_episode(101);
  const Episode w = warp_episode(e, SpeedProfile::hesitation(0.5, 0.2));
  TimeRecorder inner;
  TruePhasePredictor told(inner);
  EXPECT_EQ(told.name(), "recorder, true progress");
  OnlineProtocol p;
  std::vector<EpisodeTrace> tr;
  run_online(told, {w}, p, &tr);
  EXPECT_DOUBLE_EQ(inner.duration, 100.0);  // reset with the recorded duration
  ASSERT_EQ(static_cast<int>(inner.observed.size()), w.samples());
  for (int k = 0; k < w.samples(); ++k) {
    EXPECT_NEAR(inner.observed[static_cast<size_t>(k)], 100.0 * w.phase(k), 1e-9) << k;
    EXPECT_NEAR(tr[0].mean(k, 0), 100.0 * w.phase(k), 1e-9);
  }
  EXPECT_NEAR(told.recorded_time(60.0), 50.0, 1e-9);  // inside the stop
  EXPECT_NEAR(told.recorded_time(80.5), 60.5, 1e-9);  // between samples, after it
  // Without a phase (a recording as it was) the time is passed through.
  run_online(told, {e}, p);
  EXPECT_DOUBLE_EQ(told.recorded_time(12.5), 12.5);
}
