// (G3) and its analytic gradient against dense formulas and finite differences; type-II ML
// recovers known hyper-parameters from data drawn from a GP (math-spec §13.4).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>

#include "tandem/core/error.hpp"
#include "tandem/gp/gp_training.hpp"
#include "tandem/gp/hyper_optimizer.hpp"
#include "test_util.hpp"

using namespace tandem::gp;

TEST(GpTraining, NlmlMatchesDenseFormula) {
  std::mt19937_64 rng(3);
  const Eigen::MatrixXd X = tandem::test::randn(25, 3, rng);
  const Eigen::VectorXd y = tandem::test::randn(25, 1, rng);
  const Eigen::Vector3d log_ell(0.1, -0.3, 0.5);
  Eigen::MatrixXd K = se_ard_gram(X, X, log_ell, 0.2);
  K.diagonal().array() += std::exp(2 * -1.0);
  const double ref = 0.5 * y.dot(K.inverse() * y) + 0.5 * std::log(K.determinant()) +
                     12.5 * std::log(2 * M_PI);
  EXPECT_NEAR(se_ard_nlml(X, y, log_ell, 0.2, -1.0, nullptr), ref, 1e-9);
}

TEST(GpTraining, NlmlGradientMatchesFiniteDifferences) {
  std::mt19937_64 rng(5);
  const Eigen::MatrixXd X = tandem::test::randn(40, 3, rng);
  const Eigen::VectorXd y = (X.col(0).array().sin() + 0.5 * X.col(2).array()).matrix();
  Eigen::VectorXd th(5);
  th << 0.2, -0.1, 0.4, 0.3, -1.5;
  auto f = [&](const Eigen::VectorXd& t, Eigen::VectorXd* g) {
    return se_ard_nlml(X, y, t.head(3), t(3), t(4), g);
  };
  Eigen::VectorXd g;
  f(th, &g);
  for (int i = 0; i < 5; ++i) {
    const double h = 1e-6 * std::max(1.0, std::abs(th(i)));
    Eigen::VectorXd p = th, m = th;
    p(i) += h;
    m(i) -= h;
    const double fd = (f(p, nullptr) - f(m, nullptr)) / (2 * h);
    EXPECT_NEAR(g(i), fd, 1e-6 * std::max(1.0, std::abs(fd))) << "parameter " << i;
  }
}

TEST(GpTraining, RecoversKnownLengthScales) {
  // Data drawn from a GP with ℓ = (1.0, 2.5), α = 1, σ_n = 0.1 on [0, 10]².
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  const int N = 300;
  Eigen::MatrixXd X(N, 2);
  for (int i = 0; i < N; ++i) X.row(i) << u(rng), u(rng);
  const Eigen::Vector2d ell(1.0, 2.5);
  Eigen::MatrixXd K = se_ard_gram(X, X, ell.array().log().matrix(), 0.0);
  K.diagonal().array() += 0.01;
  const Eigen::MatrixXd L = K.llt().matrixL();
  const Eigen::MatrixXd Y = L * tandem::test::randn(N, 1, rng);

  GpTrainReport report;
  const GpModel gp = train_gp(X, Y, {}, &report);
  const Eigen::VectorXd learned = gp.hyper().log_ell.row(0).transpose().array().exp();
  std::printf("learned ell = (%.3f, %.3f), sf = %.3f, sn = %.4f (true 1.0, 2.5, 1.0, 0.1)\n",
              learned(0), learned(1), std::sqrt(gp.signal_var(0)), std::sqrt(gp.noise_var(0)));
  EXPECT_NEAR(learned(0), 1.0, 0.2);
  EXPECT_NEAR(learned(1), 2.5, 0.5);
  EXPECT_NEAR(std::sqrt(gp.noise_var(0)), 0.1, 0.03);
  // The optimum is a stationary point of the un-curbed (G3) (curbs are inactive here).
  Eigen::VectorXd g;
  Eigen::VectorXd y = Y.col(0).array() - gp.mean()(0);
  se_ard_nlml(X, y, gp.hyper().log_ell.row(0).transpose(), gp.hyper().log_sf(0), gp.hyper().log_sn(0), &g);
  EXPECT_LT(g.norm(), 1e-2 * std::abs(report.nlml[0]));
}

TEST(GpTraining, SnrCurbKeepsNoiseAwayFromZero) {
  // Noise-free data would drive σ_n → 0; the curb keeps α/σ_n near snr_max or below.
  Eigen::MatrixXd X = Eigen::VectorXd::LinSpaced(40, 0.0, 6.0);
  Eigen::MatrixXd Y = X.array().sin().matrix();
  GpTrainOptions opt;
  opt.snr_max = 100.0;
  const GpModel gp = train_gp(X, Y, opt);
  const double snr = std::sqrt(gp.signal_var(0) / gp.noise_var(0));
  EXPECT_LT(snr, 100.0 * 1.5);
}

TEST(GpTraining, RejectsBadInputAndOptions) {
  EXPECT_THROW(train_gp(Eigen::MatrixXd::Zero(1, 1), Eigen::MatrixXd::Zero(1, 1)), tandem::Error);
  Eigen::MatrixXd X = Eigen::MatrixXd::Identity(4, 2), Y = Eigen::MatrixXd::Zero(4, 1);
  Y(2, 0) = INFINITY;
  EXPECT_THROW(train_gp(X, Y), tandem::Error);
  GpTrainOptions bad;
  bad.curb_power = 3;
  EXPECT_THROW(train_gp(X, Eigen::MatrixXd::Zero(4, 1), bad), tandem::Error);
}

TEST(HyperOptimizer, FindsMinimumAndSurvivesInfeasibleRegions) {
  // A quadratic with an infeasible half-space: the best finite point is kept.
  auto f = [](const Eigen::VectorXd& x, Eigen::VectorXd& g) {
    if (x(0) > 5.0) return std::numeric_limits<double>::infinity();
    g = 2.0 * (x - Eigen::Vector2d(1.0, -2.0));
    return (x - Eigen::Vector2d(1.0, -2.0)).squaredNorm();
  };
  const MinimizeResult r = minimize_lbfgs(f, {Eigen::Vector2d(4.0, 4.0), Eigen::Vector2d(-3.0, 0.0)});
  ASSERT_TRUE(r.ok);
  EXPECT_NEAR(r.x(0), 1.0, 1e-5);
  EXPECT_NEAR(r.x(1), -2.0, 1e-5);
}

// An ignored input keeps its fixed, flat length-scale even when the targets depend on it, and
// the other inputs are trained as before; a length-scale floor is respected.
TEST(GpTraining, IgnoredInputsAndLengthScaleFloors) {
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  const int N = 150;
  Eigen::MatrixXd X(N, 2);
  Eigen::VectorXd y(N);
  for (int i = 0; i < N; ++i) {
    X.row(i) << u(rng), u(rng);
    y(i) = std::sin(X(i, 0)) + 0.5 * std::sin(2.0 * X(i, 1));
  }
  GpTrainOptions o;
  o.restarts = 1;
  o.ignored_inputs = {1};
  const GpModel g = train_gp(X, y, o);
  const double sx1 = std::sqrt((X.col(1).array() - X.col(1).mean()).square().sum() / (N - 1));
  const double flat = o.ignored_ell_ratio * std::max({sx1, X.col(1).cwiseAbs().maxCoeff(), 1.0});
  EXPECT_DOUBLE_EQ(g.hyper().log_ell(0, 1), std::log(flat));
  EXPECT_GT(std::exp(g.hyper().log_ell(0, 0)), 0.5);  // sin(x0) under noise: ℓ of order 1
  EXPECT_LT(std::exp(g.hyper().log_ell(0, 0)), 3.0);
  // Predictions do not depend on the ignored input (to the kernel's flatness, ~1e-8).
  Eigen::VectorXd m0(1), m1(1), v0(1), v1(1);
  g.predict(Eigen::Vector2d(3.0, 0.0), m0, v0);
  g.predict(Eigen::Vector2d(3.0, 10.0), m1, v1);
  EXPECT_NEAR(m0(0), m1(0), 1e-6);
  // The ignored input's variation is explained as noise.
  EXPECT_GT(std::sqrt(g.noise_var(0)), 0.2);

  GpTrainOptions fl;
  fl.restarts = 1;
  fl.ell_floor = {0.0, 20.0};
  const GpModel h = train_gp(X, y, fl);
  EXPECT_GE(std::exp(h.hyper().log_ell(0, 1)), 20.0 * 0.99);  // barrier: within its width
  GpTrainOptions bad;
  bad.ignored_inputs = {2};
  EXPECT_THROW(train_gp(X, y, bad), tandem::Error);
  bad.ignored_inputs.clear();
  bad.ell_floor = {1.0};
  EXPECT_THROW(train_gp(X, y, bad), tandem::Error);
}

TEST(GpTraining, SharedLengthScalesRecoverACommonGeometryAtAStationaryPoint) {
  // Two outputs drawn from GPs with the same ℓ = (1.0, 2.5) but different α and σ_n.
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  const int N = 250;
  Eigen::MatrixXd X(N, 2);
  for (int i = 0; i < N; ++i) X.row(i) << u(rng), u(rng);
  const Eigen::Vector2d ell(1.0, 2.5);
  const Eigen::MatrixXd K = se_ard_gram(X, X, ell.array().log().matrix(), 0.0);
  Eigen::MatrixXd Y(N, 2);
  const double sf[] = {1.0, 0.4}, sn[] = {0.1, 0.02};
  for (int a = 0; a < 2; ++a) {
    Eigen::MatrixXd Ka = sf[a] * sf[a] * K;
    Ka.diagonal().array() += sn[a] * sn[a];
    Y.col(a) = Ka.llt().matrixL() * tandem::test::randn(N, 1, rng);
  }
  GpTrainOptions o;
  o.shared_length_scales = true;
  GpTrainReport rep;
  const GpModel gp = train_gp(X, Y, o, &rep);
  ASSERT_TRUE(gp.shared_length_scales());
  EXPECT_EQ(gp.hyper().log_ell.row(0), gp.hyper().log_ell.row(1));
  const Eigen::Vector2d learned = gp.hyper().log_ell.row(0).transpose().array().exp();
  EXPECT_NEAR(learned(0), 1.0, 0.15);
  EXPECT_NEAR(learned(1), 2.5, 0.4);
  EXPECT_NEAR(std::sqrt(gp.noise_var(1)), 0.02, 0.008);
  ASSERT_EQ(rep.nlml.size(), 2u);
  // A stationary point of Σ_a (G3)_a in the shared ℓ and of each (G3)_a in its own α, σ_n.
  Eigen::VectorXd g, gsum = Eigen::VectorXd::Zero(2);
  double total = 0;
  for (int a = 0; a < 2; ++a) {
    const Eigen::VectorXd y = Y.col(a).array() - gp.mean()(a);
    total += se_ard_nlml(X, y, gp.hyper().log_ell.row(a).transpose(), gp.hyper().log_sf(a), gp.hyper().log_sn(a), &g);
    gsum += g.head(2);
    EXPECT_LT(g.tail(2).norm(), 1e-2 * std::abs(rep.nlml[static_cast<size_t>(a)])) << a;
  }
  EXPECT_LT(gsum.norm(), 1e-2 * std::abs(total));
  // And no worse than either output's own independent optimum used for both.
  const GpModel sep = train_gp(X, Y, {}, nullptr);
  for (int b = 0; b < 2; ++b) {
    double with_b = 0;
    for (int a = 0; a < 2; ++a) {
      const Eigen::VectorXd y = Y.col(a).array() - sep.mean()(a);
      with_b += se_ard_nlml(X, y, sep.hyper().log_ell.row(b).transpose(), sep.hyper().log_sf(a), sep.hyper().log_sn(a), nullptr);
    }
    EXPECT_LE(total, with_b + 1e-6) << "the ℓ of output " << b;
  }
  // One output: the same problem as the independent training.
  const GpModel one = train_gp(X, Y.col(0), o, nullptr), ref = train_gp(X, Y.col(0), {}, nullptr);
  EXPECT_TRUE(one.hyper().log_ell.isApprox(ref.hyper().log_ell, 1e-12));
}
