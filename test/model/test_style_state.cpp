// The style state (docs/model.md "Style state"): its layout and structure in a trained model,
// and, on an analytic family of demonstrations, that the filter learns a person's style from
// the human alone and predicts the robot better than the mean demonstration.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <random>

#include "model_fixture.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "tandem/model/training.hpp"

namespace model = tandem::model;
using tandem::filter::Targets;
using tandem::io::Demonstration;

TEST(StyleState, LayoutTargetsAndInitialBelief) {
  const model::Bundle& b = tandem::test::small_bundle();  // 8 demonstrations per task
  EXPECT_EQ(b.layout.style, model::auto_style_dims(8));
  EXPECT_EQ(b.layout.style, 1);
  EXPECT_TRUE(b.layout.phase && b.layout.rate && !b.layout.velocities);
  const int J = b.joints(), D = b.layout.dim();
  ASSERT_EQ(D, J + 2 + b.layout.style);
  const auto names = b.layout.names(b.robot_dofs);
  EXPECT_EQ(names[J], "phase");
  EXPECT_EQ(names[J + 1], "phase_rate");
  EXPECT_EQ(names[J + 2], "style_1");
  for (const auto& t : b.tasks) {
    for (int i = 0; i < J; ++i) EXPECT_EQ(t.filter->target(i), Targets::absolute);
    EXPECT_EQ(t.filter->target(J), Targets::advance);  // s_k = s_{k−1} + ρ_{k−1} exactly
    for (int i = J + 1; i < D; ++i) EXPECT_EQ(t.filter->target(i), Targets::delta);
    // f's joints ignore the joints and the rate (rate invariance).
    for (int a = 0; a < J; ++a) EXPECT_GE(std::exp(t.filter->f().hyper().log_ell(a, J + 1)), 1e4);
    // Style coordinates have unit variance over the demonstrations and mean 0.
    EXPECT_NEAR(t.initial_mean(J + 2), 0.0, 1e-12);
    EXPECT_NEAR(t.initial_cov(J + 2, J + 2), 1.0, 1e-6);
    EXPECT_GT(t.style_variance_kept, 0.0);
    EXPECT_LE(t.style_variance_kept, 1.0);
    // h ignores the joints and the rate: flat length-scales (>= 1e4) along them.
    const auto& h = t.filter->h();
    for (int a = 0; a < h.e(); ++a) {
      for (int d = 0; d < J; ++d) EXPECT_GE(std::exp(h.hyper().log_ell(a, d)), 1e4);
      EXPECT_GE(std::exp(h.hyper().log_ell(a, J + 1)), 1e4);
      EXPECT_GE(std::exp(h.hyper().log_ell(a, J + 2)), 10.0 * 0.99);  // style floor
    }
  }
}

TEST(StyleState, AutoDimensionRule) {
  EXPECT_EQ(model::auto_style_dims(3), 1);
  EXPECT_EQ(model::auto_style_dims(12), 2);
  EXPECT_EQ(model::auto_style_dims(40), 8);
  EXPECT_EQ(model::auto_style_dims(1000), 8);
  model::TrainOptions o;
  o.style = 2;
  o.phase_rate = false;
  EXPECT_NE(o.validate().find("phase and its rate"), std::string::npos);
  o.style = 17;
  o.phase_rate = true;
  EXPECT_FALSE(o.validate().empty());
}

// Demonstrations r = 0..R−1 with an amplitude a_r: human π(s) = a_r sin(πs) (plus a fixed
// offset), robot q(s) = a_r (1 − cos πs). The robot's amplitude is only visible through the
// human's. A new person with an amplitude unlike the mean: the style-state filter must recover
// it (robot RMSE well below the mean demonstration's) and its style coordinate must move from
// the prior towards the person's side.
TEST(StyleState, LearnsTheAmplitudeFromTheHuman) {
  const int R = 12, T = 41;
  const double period = 0.05;
  auto demo = [&](double a, double dur, bool human) {
    return tandem::test::analytic_demo(a, static_cast<int>(std::lround(dur / period)) + 1, period, human);
  };
  std::vector<Demonstration> H, Rb;
  for (int r = 0; r < R; ++r) {
    const double a = 0.2 + 0.6 * r / (R - 1), dur = 1.8 + 0.4 * ((r * 7) % R) / double(R - 1);
    H.push_back(demo(a, dur, true));
    Rb.push_back(demo(a, dur, false));
  }
  model::TrainOptions o = tandem::test::small_train_options();
  o.style = 1;
  const model::TaskModel tm = model::train_task("amp", H, Rb, period, o);
  const double a_new = 0.75;  // in the range, far from the mean 0.5
  const Demonstration h = demo(a_new, (T - 1) * period, true), q = demo(a_new, (T - 1) * period, false);
  const model::FilteredSequence fs = model::filter_sequence(tm, h.position, Eigen::MatrixXd::Zero(1, 1));
  double se = 0, se_prior = 0;
  for (int k = 0; k < T; ++k) {
    const double s = double(k) / (T - 1), prior = 0.5 * (1.0 - std::cos(M_PI * s));
    EXPECT_EQ(fs.status[k], 0);
    se += std::pow(fs.mean(k, 0) - q.position(k, 0), 2);
    se_prior += std::pow(prior - q.position(k, 0), 2);
  }
  const double rmse = std::sqrt(se / T), rmse_prior = std::sqrt(se_prior / T);
  std::printf("analytic amplitudes: robot RMSE %.4f (mean demonstration %.4f), style %.3f ± %.3f\n", rmse,
              rmse_prior, fs.mean(T - 1, 3), fs.sd(T - 1, 3));
  EXPECT_LT(rmse, 0.3 * rmse_prior);
  // The person is above the mean amplitude: their style coordinate has the sign of the
  // training point with the largest human position (the largest amplitude).
  Eigen::Index top = 0;
  tm.filter->h().targets().col(0).maxCoeff(&top);
  const double z_big = tm.filter->h().inputs()(top, 3);
  EXPECT_GT(fs.mean(T - 1, 3) * z_big, 0.0);
  EXPECT_LT(fs.sd(T - 1, 3), 0.5);  // learned from the prior's 1
}

// h's noise calibration (TrainOptions::calibration_folds) and the recording noise
// (TrainOptions::recording_noise), on the analytic family with a white human recording noise:
// the calibrated model differs from the uncalibrated one only in h's noise, by exactly κ; κ ≥ 1
// and, when it is raised, the cross-validated NIS moves towards F = 1; the recording noise is
// at least the human noise's variance put in (minus what the smoothing keeps).
TEST(StyleState, NoiseCalibrationChangesOnlyHsNoiseByKappa) {
  const int R = 12;
  const double period = 0.05, noise = 0.02;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> nd(0.0, noise);
  std::vector<Demonstration> H, Rb;
  for (int r = 0; r < R; ++r) {
    const double a = 0.2 + 0.6 * r / (R - 1), dur = 1.8 + 0.4 * ((r * 7) % R) / double(R - 1);
    const int n = static_cast<int>(std::lround(dur / period)) + 1;
    Demonstration h, q;
    h.time = q.time = Eigen::VectorXd::LinSpaced(n, 0.0, (n - 1) * period);
    h.position.resize(n, 1);
    q.position.resize(n, 1);
    for (int k = 0; k < n; ++k) {
      const double s = double(k) / (n - 1);
      h.position(k, 0) = 0.3 + a * std::sin(M_PI * s) + nd(rng);
      q.position(k, 0) = a * (1.0 - std::cos(M_PI * s));
    }
    h.source = q.source = "analytic";
    h.dofs = {"hand"};
    q.dofs = {"joint"};
    h.velocity = tandem::io::estimate_velocity(h.time, h.position);
    q.velocity = tandem::io::estimate_velocity(q.time, q.position);
    H.push_back(h);
    Rb.push_back(q);
  }
  model::TrainOptions o = tandem::test::small_train_options();
  o.style = 1;
  o.calibration_folds = 0;
  const model::TaskModel plain = model::train_task("amp", H, Rb, period, o);
  o.calibration_folds = 4;
  const model::TaskModel cal = model::train_task("amp", H, Rb, period, o);
  std::printf("calibration: kappa %.3f, NIS %.3f -> %.3f; h noise sd %.4f (recording noise put in %.4f)\n",
              cal.noise_inflation, cal.calibration_nis_before, cal.calibration_nis_after,
              std::exp(plain.filter->h().hyper().log_sn(0)), noise);
  EXPECT_EQ(plain.noise_inflation, 1.0);
  EXPECT_GE(cal.noise_inflation, 1.0);
  EXPECT_GT(cal.calibration_nis_before, 0.0);
  if (cal.noise_inflation > 1.0) {
    EXPECT_GT(cal.calibration_nis_before, 1.0);
    EXPECT_LT(cal.calibration_nis_after, cal.calibration_nis_before);
  } else {
    EXPECT_LE(cal.calibration_nis_before, 1.0);
  }
  EXPECT_EQ(cal.filter->f().hyper().log_sn, plain.filter->f().hyper().log_sn);
  EXPECT_EQ(cal.filter->h().hyper().log_ell, plain.filter->h().hyper().log_ell);
  EXPECT_NEAR(cal.filter->h().hyper().log_sn(0) - plain.filter->h().hyper().log_sn(0),
              0.5 * std::log(cal.noise_inflation), 1e-12);
  EXPECT_EQ(cal.initial_cov, plain.initial_cov);
  // The speed-range option: ρ's prior sd covers 0.5–2 × the mean rate (4 sd), and ρ is
  // uncorrelated with the rest of P_0; the rest of P_0 is unchanged.
  o.calibration_folds = 0;
  o.rate_range_lo = 0.5;
  o.rate_range_hi = 2.0;
  const model::TaskModel wide = model::train_task("amp", H, Rb, period, o);
  const int ir = 2;  // [q | s | ρ | z]
  EXPECT_NEAR(std::sqrt(wide.initial_cov(ir, ir)), 0.375 * wide.initial_mean(ir), 1e-12);
  EXPECT_LT(plain.initial_cov(ir, ir), wide.initial_cov(ir, ir));
  for (int i = 0; i < 4; ++i) {
    if (i == ir) continue;
    EXPECT_EQ(wide.initial_cov(i, ir), 0.0);
    EXPECT_EQ(wide.initial_cov(ir, i), 0.0);
    for (int j = 0; j < 4; ++j) {
      if (j != ir) {
        EXPECT_EQ(wide.initial_cov(i, j), plain.initial_cov(i, j));
      }
    }
  }
  // The smoothing keeps a little of the noise; most of it is in the recording-noise term.
  EXPECT_GE(std::exp(plain.filter->h().hyper().log_sn(0)), 0.7 * noise);
}
