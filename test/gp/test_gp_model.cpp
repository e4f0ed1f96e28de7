// GpModel: (G1)–(G2) against direct dense formulas, the jitter ladder, and input checks.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "tandem/core/error.hpp"
#include "tandem/gp/gp_model.hpp"
#include "tandem/gp/jitter_cholesky.hpp"
#include "filter/gp_reference.hpp"
#include "test_util.hpp"

using namespace tandem::gp;

namespace {
GpHyper make_hyper(int E, int D, double ell, double sf, double sn) {
  return GpHyper{Eigen::MatrixXd::Constant(E, D, std::log(ell)), Eigen::VectorXd::Constant(E, std::log(sf)),
                 Eigen::VectorXd::Constant(E, std::log(sn))};
}
// 30 seeded 2-D inputs and two smooth outputs with different length-scales (noise sd `sn`).
struct TwoOutputs {
  Eigen::MatrixXd X, Y;
  GpHyper h;
  Eigen::Vector2d m0{0.2, 1.0};
};
TwoOutputs two_outputs(std::uint64_t seed, double sn) {
  std::mt19937_64 rng(seed);
  TwoOutputs t{tandem::test::randn(30, 2, rng), Eigen::MatrixXd(30, 2), make_hyper(2, 2, 0.9, 1.2, sn)};
  t.Y.col(0) = (t.X.col(0).array().sin() + 0.3 * t.X.col(1).array()).matrix();
  t.Y.col(1) = (t.X.col(1).array().cos() * 2.0 + 1.0).matrix();
  t.h.log_ell(1, 0) = std::log(1.7);  // outputs with different length-scales
  return t;
}
}  // namespace

TEST(GpModel, PredictionMatchesDenseFormulas) {
  const int E = 2;
  const auto [X, Y, h, m0] = two_outputs(11, 0.1);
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

// FITC (Snelson & Ghahramani 2006): the model's M-dimensional β and R against the N-dimensional
// dense formulas of the test reference, at points inside and outside the data.
TEST(GpModel, FitcPredictionMatchesDenseFormulas) {
  const int M = 9, N = 45, D = 2, E = 2;
  const GpModel g = tandem::test::make_fitc_gp(M, N, D, E, 21);
  ASSERT_TRUE(g.sparse());
  EXPECT_EQ(g.n(), M);
  EXPECT_EQ(g.n_data(), N);
  EXPECT_EQ(g.inputs().rows(), M);
  EXPECT_EQ(g.data_inputs().rows(), N);
  std::mt19937_64 rng(5);
  const Eigen::MatrixXd Xs = 1.5 * tandem::test::randn(D, 12, rng);
  Eigen::MatrixXd mean_ref, var_ref;
  tandem::test::fitc_dense_points(g, Xs, mean_ref, var_ref);
  for (Eigen::Index k = 0; k < Xs.cols(); ++k) {
    Eigen::VectorXd mean(E), var(E);
    g.predict(Xs.col(k), mean, var);
    for (int a = 0; a < E; ++a) {
      EXPECT_NEAR(mean(a), mean_ref(a, k), 1e-9) << "point " << k << " output " << a;
      EXPECT_NEAR(var(a), var_ref(a, k), 1e-9) << "point " << k << " output " << a;
      EXPECT_GE(var(a), 0.0);
      EXPECT_LE(var(a), g.signal_var(a));
    }
  }
  // R = K_mm⁻¹ − A⁻¹ is symmetric positive semi-definite (A ⪰ K_mm).
  for (int a = 0; a < E; ++a) {
    EXPECT_EQ((g.inv_gram(a) - g.inv_gram(a).transpose()).cwiseAbs().maxCoeff(), 0.0);
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(g.inv_gram(a));
    EXPECT_GT(es.eigenvalues().minCoeff(), -1e-9 * es.eigenvalues().maxCoeff());
    EXPECT_GE(g.jitter(a), kFitcRidge * g.signal_var(a));
  }
  // Far from every inducing input the posterior is the prior.
  Eigen::VectorXd mean(E), var(E);
  g.predict(Eigen::VectorXd::Constant(D, 50.0), mean, var);
  for (int a = 0; a < E; ++a) {
    EXPECT_NEAR(mean(a), g.mean()(a), 1e-12);
    EXPECT_NEAR(var(a), g.signal_var(a), 1e-12);
  }
}

// With every datum as an inducing input, Q_nn = K_nn up to the ridge δ and FITC is the exact
// posterior: the difference is of order δ/σ_n² (here 1.4e-6 · 1.44 / 0.09 ≈ 2e-5).
TEST(GpModel, FitcWithTheDataAsInducingInputsIsTheExactPosterior) {
  const int D = 2, E = 2;
  const auto [X, Y, h, m0] = two_outputs(17, 0.3);
  std::mt19937_64 rng(18);
  const GpModel exact(X, Y, h, m0);
  const GpModel fitc = GpModel::fitc(X, X, Y, h, m0);
  for (int k = 0; k < 10; ++k) {
    const Eigen::VectorXd xs = tandem::test::randn(D, 1, rng);
    Eigen::VectorXd me(E), ve(E), mf(E), vf(E);
    exact.predict(xs, me, ve);
    fitc.predict(xs, mf, vf);
    for (int a = 0; a < E; ++a) {
      EXPECT_NEAR(mf(a), me(a), 2e-4) << "point " << k;
      EXPECT_NEAR(vf(a), ve(a), 2e-4) << "point " << k;
    }
  }
  // The tolerance is not vacuous: an FITC of 10 inducing inputs differs by far more.
  const GpModel coarse = GpModel::fitc(X.topRows(10), X, Y, h, m0);
  Eigen::VectorXd me(E), ve(E), mc(E), vc(E);
  const Eigen::Vector2d xs(0.4, -0.3);
  exact.predict(xs, me, ve);
  coarse.predict(xs, mc, vc);
  EXPECT_GT((mc - me).cwiseAbs().maxCoeff() + (vc - ve).cwiseAbs().maxCoeff(), 1e-2);
}

TEST(GpModel, WithHyperKeepsThePosteriorAndTheData) {
  const GpModel g = tandem::test::make_fitc_gp(7, 30, 3, 2, 41);
  GpHyper h = g.hyper();
  h.log_sn.array() += 0.5;
  const GpModel w = g.with_hyper(h);
  EXPECT_TRUE(w.sparse());
  EXPECT_EQ(w.inputs(), g.inputs());
  EXPECT_EQ(w.data_inputs(), g.data_inputs());
  EXPECT_EQ(w.targets(), g.targets());
  const GpModel ref = GpModel::fitc(g.inputs(), g.data_inputs(), g.targets(), h, g.mean());
  EXPECT_EQ(w.beta(), ref.beta());
  EXPECT_EQ(w.inv_gram(1), ref.inv_gram(1));
  const GpModel e = tandem::test::make_gp(20, 3, 2, 43);
  const GpModel we = e.with_hyper(h);
  EXPECT_FALSE(we.sparse());
  EXPECT_EQ(we.beta(), GpModel(e.inputs(), e.targets(), h, e.mean()).beta());
  EXPECT_EQ(&e.data_inputs(), &e.inputs());
}

TEST(GpModel, OutputsKeepThePosteriorAndTheirColumns) {
  for (const GpModel& g : {tandem::test::make_fitc_gp(7, 30, 3, 3, 45), tandem::test::make_gp(20, 3, 3, 47)}) {
    const GpModel s = g.outputs({2, 0});
    EXPECT_EQ(s.sparse(), g.sparse());
    EXPECT_EQ(s.e(), 2);
    EXPECT_EQ(s.n_data(), g.n_data());
    EXPECT_TRUE(tandem::test::same_bits(s.beta().col(0), g.beta().col(2)));
    EXPECT_TRUE(tandem::test::same_bits(s.beta().col(1), g.beta().col(0)));
    EXPECT_TRUE(tandem::test::same_bits(s.inv_gram(0), g.inv_gram(2)));
    EXPECT_TRUE(tandem::test::same_bits(s.hyper().log_ell.row(1), g.hyper().log_ell.row(0)));
    EXPECT_EQ(s.mean()(0), g.mean()(2));
  }
  EXPECT_THROW(tandem::test::make_gp(20, 3, 3, 47).outputs({3}), tandem::Error);
  EXPECT_THROW(tandem::test::make_gp(20, 3, 3, 47).outputs({}), tandem::Error);
}

TEST(GpModel, FitcRejectsBadInducingInputs) {
  const GpModel g = tandem::test::make_gp(12, 2, 1, 3);
  auto fitc = [&](const Eigen::MatrixXd& Z) { return GpModel::fitc(Z, g.inputs(), g.targets(), g.hyper(), g.mean()); };
  EXPECT_THROW(fitc(Eigen::MatrixXd::Zero(13, 2)), tandem::Error);  // M > N
  EXPECT_THROW(fitc(Eigen::MatrixXd::Zero(0, 2)), tandem::Error);
  EXPECT_THROW(fitc(Eigen::MatrixXd::Zero(4, 3)), tandem::Error);   // wrong D
  Eigen::MatrixXd Z = Eigen::MatrixXd::Zero(4, 2);
  Z(1, 1) = std::nan("");
  EXPECT_THROW(fitc(Z), tandem::Error);
  // Duplicate inducing inputs are factored with the ridge (and the ladder when needed).
  EXPECT_NO_THROW(fitc(Eigen::MatrixXd::Zero(4, 2)));
}

// The FITC sums over the data run in blocks of 2048 rows: with N = 5000 (three blocks) β and R
// equal the same algebra over all rows at once, written out here (M×N matrices, no blocks).
TEST(GpModel, FitcOverSeveralDataBlocksEqualsTheWholeSums) {
  std::mt19937_64 rng(61);
  const int N = 5000, M = 6;
  const Eigen::MatrixXd X = 3.0 * tandem::test::randn(N, 1, rng);
  const Eigen::MatrixXd Y = (X.array().sin() + 0.1 * tandem::test::randn(N, 1, rng).array()).matrix();
  const Eigen::MatrixXd Z = Eigen::VectorXd::LinSpaced(M, -4.0, 4.0);
  const GpHyper h = make_hyper(1, 1, 1.1, 0.9, 0.2);
  const Eigen::VectorXd m0 = Eigen::VectorXd::Constant(1, 0.05);
  const GpModel g = GpModel::fitc(Z, X, Y, h, m0);
  const double sf2 = 0.81, sn2 = 0.04;
  Eigen::MatrixXd Kmm = se_ard_gram(Z, Z, h.log_ell.row(0).transpose(), h.log_sf(0));
  Kmm.diagonal().array() += g.jitter(0);
  const Eigen::MatrixXd L = Kmm.llt().matrixL();
  const Eigen::MatrixXd V = L.triangularView<Eigen::Lower>().solve(se_ard_gram(Z, X, h.log_ell.row(0).transpose(), h.log_sf(0)));
  const Eigen::ArrayXd lam = (sf2 - V.colwise().squaredNorm().transpose().array()).max(0.0) + sn2;
  const Eigen::MatrixXd B = Eigen::MatrixXd::Identity(M, M) + V * lam.inverse().matrix().asDiagonal() * V.transpose();
  const Eigen::VectorXd w = V * ((Y.col(0).array() - m0(0)) / lam).matrix();
  const Eigen::VectorXd beta = L.transpose().triangularView<Eigen::Upper>().solve(B.llt().solve(w));
  const Eigen::MatrixXd Li = L.inverse();
  const Eigen::MatrixXd R = Li.transpose() * (Eigen::MatrixXd::Identity(M, M) - B.inverse()) * Li;
  EXPECT_LE((g.beta().col(0) - beta).cwiseAbs().maxCoeff(), 1e-9 * beta.cwiseAbs().maxCoeff());
  EXPECT_LE((g.inv_gram(0) - R).cwiseAbs().maxCoeff(), 1e-9 * R.cwiseAbs().maxCoeff());
  EXPECT_GT(beta.cwiseAbs().maxCoeff(), 0.1);  // not a vacuous comparison
}
