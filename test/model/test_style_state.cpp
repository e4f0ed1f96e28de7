// The style state (docs/model.md "Style state"): its layout and structure in a trained model,
// and, on an analytic family of demonstrations, that the filter learns a person's style from
// the human alone and predicts the robot better than the mean demonstration.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "model_fixture.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "tandem/model/training.hpp"

namespace model = tandem::model;
using tandem::filter::Targets;
using tandem::learn::Demonstration;

TEST(StyleState, LayoutTargetsAndInitialBelief) {
  const model::Bundle& b = tandem::test::small_bundle();  // 8 demonstrations per task
  EXPECT_EQ(b.style, model::auto_style_dims(8));
  EXPECT_EQ(b.style, 1);
  EXPECT_TRUE(b.phase && b.phase_rate);
  const int J = b.joints(), D = b.state_dim();
  ASSERT_EQ(D, J + 2 + b.style);
  EXPECT_EQ(b.state_names()[J], "phase");
  EXPECT_EQ(b.state_names()[J + 1], "phase_rate");
  EXPECT_EQ(b.state_names()[J + 2], "style_1");
  for (const auto& t : b.tasks) {
    for (int i = 0; i < J; ++i) EXPECT_EQ(t.filter->target(i), Targets::absolute);
    for (int i = J; i < D; ++i) EXPECT_EQ(t.filter->target(i), Targets::delta);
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
    Demonstration d;
    const int n = static_cast<int>(std::lround(dur / period)) + 1;
    d.time = Eigen::VectorXd::LinSpaced(n, 0.0, (n - 1) * period);
    d.position.resize(n, 1);
    for (int k = 0; k < n; ++k) {
      const double s = double(k) / (n - 1);
      d.position(k, 0) = human ? 0.3 + a * std::sin(M_PI * s) : a * (1.0 - std::cos(M_PI * s));
    }
    d.source = "analytic";
    d.dofs = {human ? "hand" : "joint"};
    d.velocity = tandem::learn::estimate_velocity(d.time, d.position);
    return d;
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
