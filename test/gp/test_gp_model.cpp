// GpModel: (G1)–(G2) against direct dense formulas, the jitter ladder, and input checks.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "tandem/core/error.hpp"
#include "tandem/gp/gp_model.hpp"
#include "tandem/gp/jitter_cholesky.hpp"
#include "test_util.hpp"

using namespace tandem::gp;

namespace {
GpHyper make_hyper(int E, int D, double ell, double sf, double sn) {
  return GpHyper{Eigen::MatrixXd::Constant(E, D, std::log(ell)), Eigen::VectorXd::Constant(E, std::log(sf)),
                 Eigen::VectorXd::Constant(E, std::log(sn))};
}
}  // namespace

TEST(GpModel, PredictionMatchesDenseFormulas) {
  std::mt19937_64 rng(11);
  const int N = 30, D = 2, E = 2;
  const Eigen::MatrixXd X = tandem::test::randn(N, D, rng);
  Eigen::MatrixXd Y(N, E);
  Y.col(0) = (X.col(0).array().sin() + 0.3 * X.col(1).array()).matrix();
  Y.col(1) = (X.col(1).array().cos() * 2.0 + 1.0).matrix();
  GpHyper h = make_hyper(E, D, 0.9, 1.2, 0.1);
  h.log_ell(1, 0) = std::log(1.7);  // outputs with different length-scales
  const Eigen::Vector2d m0(0.2, 1.0);
  const GpModel gp(X, Y, h, m0);
  EXPECT_FALSE(gp.shared_length_scales());

  const Eigen::Vector2d xs(0.3, -0.2);
  Eigen::VectorXd mean(E), var(E);
  gp.predict(xs, mean, var);
  for (int a = 0; a < E; ++a) {
    Eigen::MatrixXd K = se_ard_gram(X, X, h.log_ell.row(a).transpose(), h.log_sf(a));
    K.diagonal().array() += std::exp(2 * h.log_sn(a));
    const Eigen::MatrixXd Ki = K.inverse();  // reference only
    const Eigen::VectorXd ks = se_ard_gram(X, xs.transpose(), h.log_ell.row(a).transpose(), h.log_sf(a));
    const Eigen::VectorXd y = Y.col(a).array() - m0(a);
    EXPECT_NEAR(mean(a), m0(a) + ks.dot(Ki * y), 1e-10);
    EXPECT_NEAR(var(a), std::exp(2 * h.log_sf(a)) - ks.dot(Ki * ks), 1e-10);
    EXPECT_TRUE(gp.inv_gram(a).isApprox(Ki, 1e-8));
    EXPECT_TRUE((gp.chol(a) * gp.chol(a).transpose()).isApprox(K, 1e-12));
  }
}

TEST(GpModel, JitterLadderIsUsedAndReported) {
  // Duplicate inputs with a tiny noise: K̃ is numerically singular.
  Eigen::MatrixXd X(4, 1);
  X << 0.0, 0.0, 1e-9, 1.0;
  Eigen::MatrixXd Y(4, 1);
  Y << 1.0, 1.0, 1.0, 0.0;
  const GpModel gp(X, Y, make_hyper(1, 1, 1.0, 1.0, 1e-12), Eigen::VectorXd::Zero(1));
  EXPECT_GT(gp.jitter(0), 0.0);
  EXPECT_TRUE(gp.beta().allFinite());
  // β is consistent with the same jittered matrix.
  Eigen::MatrixXd K = se_ard_gram(X, X, Eigen::VectorXd::Zero(1), 0.0);
  K.diagonal().array() += 1e-24 + gp.jitter(0);
  EXPECT_LT((K * gp.beta() - Y).norm(), 1e-6);

  const JitterCholesky bad = jitter_cholesky(-Eigen::MatrixXd::Identity(3, 3));
  EXPECT_FALSE(bad.ok);
}

TEST(GpModel, RejectsBadInput) {
  const Eigen::MatrixXd X = Eigen::MatrixXd::Zero(3, 2), Y = Eigen::MatrixXd::Zero(3, 1);
  EXPECT_THROW(GpModel(X, Eigen::MatrixXd::Zero(2, 1), make_hyper(1, 2, 1, 1, 0.1), Eigen::VectorXd::Zero(1)),
               tandem::Error);
  EXPECT_THROW(GpModel(X, Y, make_hyper(1, 3, 1, 1, 0.1), Eigen::VectorXd::Zero(1)), tandem::Error);
  Eigen::MatrixXd Xn = X;
  Xn(1, 1) = std::nan("");
  EXPECT_THROW(GpModel(Xn, Y, make_hyper(1, 2, 1, 1, 0.1), Eigen::VectorXd::Zero(1)), tandem::Error);
  const GpModel ok(Eigen::MatrixXd::Identity(3, 2), Y, make_hyper(1, 2, 1, 1, 0.1), Eigen::VectorXd::Zero(1));
  Eigen::VectorXd m(1), v(1);
  EXPECT_THROW(ok.predict(Eigen::Vector3d::Zero(), m, v), tandem::Error);
  EXPECT_THROW(ok.predict(Eigen::Vector2d(std::nan(""), 0), m, v), tandem::Error);
}
