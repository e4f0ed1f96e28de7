// Interaction ProMP baseline (math-spec §9): the basis, the ridge fit, (I1)–(I3) against the dense
// joint-Gaussian formula with explicit inverses, the observation likelihood, phase estimation
// over time scalings on synthetic data, and input checks.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "tandem/core/error.hpp"
#include "tandem/eval/promp.hpp"
#include "test_util.hpp"

using namespace tandem::eval;
using tandem::io::Demonstration;
using tandem::test::randn;

namespace {

// A random model with P human and Q robot DoFs: Σ_w = AAᵀ/n + 0.01 I.
Promp random_model(int B, int P, int Q, std::mt19937_64& rng) {
  const int nw = B * (P + Q);
  const Eigen::MatrixXd A = randn(nw, nw, rng);
  Eigen::MatrixXd S = A * A.transpose() / nw;
  S.diagonal().array() += 0.01;
  Eigen::VectorXd noise(P + Q);
  for (int d = 0; d < P + Q; ++d) noise(d) = 0.01 * (1 + d);
  return Promp(PrompBasis(B, 0.6), P, Q, randn(nw, 1, rng), S, noise, 100.0);
}

// Dense H (P × n_w) of one observation at phase z, written out from (I1)'s definition.
Eigen::MatrixXd dense_H(const Promp& m, double z) {
  const int B = m.basis().size(), P = m.human_dof();
  Eigen::VectorXd psi(B);
  m.basis().eval(z, psi);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(P, m.n_weights());
  for (int p = 0; p < P; ++p) H.block(p, p * B, 1, B) = psi.transpose();
  return H;
}

// Synthetic demonstration pairs whose shape pins the phase: human (sin 2πz, z²) and robot
// cos 2πz, with per-demonstration amplitude and offset, durations T_i samples (t = 0 … T_i).
void synth_pair(double T, double amp, double off, double noise_sd, std::mt19937_64& rng,
                Demonstration& h, Demonstration& r) {
  std::normal_distribution<double> n(0.0, noise_sd);
  const int N = static_cast<int>(T) + 1;
  h.dofs = {"hx", "hy"};
  r.dofs = {"rx"};
  h.time = r.time = Eigen::VectorXd::LinSpaced(N, 0.0, T);
  h.position.resize(N, 2);
  r.position.resize(N, 1);
  for (int k = 0; k < N; ++k) {
    const double z = h.time(k) / T;
    h.position(k, 0) = amp * std::sin(2 * M_PI * z) + off + n(rng);
    h.position(k, 1) = z * z + 0.1 * off + n(rng);
    r.position(k, 0) = amp * std::cos(2 * M_PI * z) - off + n(rng);
  }
  h.velocity = tandem::io::estimate_velocity(h.time, h.position);
  r.velocity = tandem::io::estimate_velocity(r.time, r.position);
  h.source = r.source = "synthetic";
}

}  // namespace

TEST(PrompBasis, RowsSumToOneAndMatchTheDefinition) {
  for (int B : {2, 5, 15, 30}) {
    const PrompBasis basis(B, 0.6);
    Eigen::VectorXd psi(B);
    for (double z : {-0.5, 0.0, 0.013, 0.25, 0.5, 0.77, 1.0, 1.4, 30.0}) {
      basis.eval(z, psi);
      EXPECT_NEAR(psi.sum(), 1.0, 1e-14) << "B=" << B << " z=" << z;
      EXPECT_TRUE((psi.array() >= 0.0).all());
      // Independent form: ratio of unnormalised Gaussians to their sum (only where no underflow).
      if (std::abs(z) < 2.0) {
        const double h = 0.6 / (B - 1);
        Eigen::VectorXd b(B);
        for (int i = 0; i < B; ++i) {
          const double c = static_cast<double>(i) / (B - 1);
          b(i) = std::exp(-(z - c) * (z - c) / (2 * h * h));
        }
        if (b.sum() > 1e-200) {
          EXPECT_LT((psi - b / b.sum()).cwiseAbs().maxCoeff(), 1e-12);
        }
      }
    }
  }
  // Far outside, the nearest basis carries everything (no 0/0).
  const PrompBasis basis(15, 0.6);
  Eigen::VectorXd psi(15);
  basis.eval(30.0, psi);
  EXPECT_NEAR(psi(14), 1.0, 1e-12);
  EXPECT_THROW(PrompBasis(1, 0.6), tandem::Error);
  EXPECT_THROW(PrompBasis(15, 0.0), tandem::Error);
  EXPECT_THROW(PrompBasis(15, std::nan("")), tandem::Error);
}

TEST(Promp, RidgeFitRecoversKnownWeights) {
  std::mt19937_64 rng(11);
  const PrompBasis basis(15, 0.6);
  const Eigen::MatrixXd W = randn(15, 3, rng);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::VectorXd z(150);  // uneven phases
  for (int i = 0; i < z.size(); ++i) z(i) = u(rng);
  const Eigen::MatrixXd Y = basis.matrix(z) * W;
  const Eigen::MatrixXd W_fit = Promp::fit_weights(basis, z, Y, 1e-12);
  EXPECT_LT((W_fit - W).cwiseAbs().maxCoeff(), 1e-6);
  // The ridge pulls towards 0 as λ grows: ‖W_λ‖ decreases.
  EXPECT_LT(Promp::fit_weights(basis, z, Y, 10.0).norm(), W_fit.norm());
}

TEST(Promp, FitGivesSampleMeanAndShrunkCovarianceOfTheWeights) {
  // Demonstrations built exactly from known weights: the fitted μ_w, Σ_w must be the sample
  // mean and (unbiased) covariance of those weights plus the documented shrinkage.
  std::mt19937_64 rng(12);
  const int B = 6, R = 9;
  const PrompBasis basis(B, 0.6);
  std::vector<Demonstration> human, robot;
  Eigen::MatrixXd Wall(3 * B, R);
  for (int i = 0; i < R; ++i) {
    const Eigen::MatrixXd W = randn(B, 3, rng);
    Wall.col(i) = Eigen::Map<const Eigen::VectorXd>(W.data(), 3 * B);
    const int N = 40 + 7 * i;
    Demonstration h, r;
    h.dofs = {"h0", "h1"};
    r.dofs = {"r0"};
    h.time = r.time = Eigen::VectorXd::LinSpaced(N, 0.0, 0.01 * (N - 1));
    const Eigen::MatrixXd Y = basis.matrix(h.time / h.duration()) * W;
    h.position = Y.leftCols(2);
    r.position = Y.rightCols(1);
    human.push_back(h);
    robot.push_back(r);
  }
  PrompOptions opt;
  opt.basis = B;
  opt.ridge = 1e-12;
  const Promp m = Promp::fit(human, robot, opt);
  const Eigen::VectorXd mu = Wall.rowwise().mean();
  const Eigen::MatrixXd C = Wall.colwise() - mu;
  Eigen::MatrixXd S = C * C.transpose() / (R - 1);
  S.diagonal().array() += opt.shrinkage * S.trace() / (3 * B);
  EXPECT_LT((m.weight_mean() - mu).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((m.weight_cov() - S).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT(m.noise_var().maxCoeff(), 1e-10);  // exact fits: residuals ≈ 0
  EXPECT_NEAR(m.mean_duration(), 0.01 * (39 + 3.5 * 8), 1e-12);
}

TEST(Promp, SequentialConditioningEqualsTheDenseJointGaussian) {
  std::mt19937_64 rng(13);
  const int B = 6, P = 2, Q = 3;
  const Promp m = random_model(B, P, Q, rng);
  const int n = 7;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Eigen::VectorXd z(n);
  for (int j = 0; j < n; ++j) z(j) = u(rng);
  const Eigen::MatrixXd Y = randn(n, P, rng);
  Eigen::MatrixXd R(P, P);
  R << 0.05, 0.01, 0.01, 0.03;

  // Dense reference: joint Gaussian of (w, y_1..y_n); condition with explicit inverses.
  Eigen::MatrixXd H(n * P, m.n_weights());
  Eigen::MatrixXd Rb = Eigen::MatrixXd::Zero(n * P, n * P);
  Eigen::VectorXd y(n * P);
  for (int j = 0; j < n; ++j) {
    H.middleRows(j * P, P) = dense_H(m, z(j));
    Rb.block(j * P, j * P, P, P) = R;
    y.segment(j * P, P) = Y.row(j).transpose();
  }
  const Eigen::MatrixXd Syy = H * m.weight_cov() * H.transpose() + Rb;
  const Eigen::MatrixXd Swy = m.weight_cov() * H.transpose();
  const Eigen::MatrixXd Syy_inv = Syy.inverse();
  const Eigen::VectorXd r = y - H * m.weight_mean();
  const Eigen::VectorXd mu_ref = m.weight_mean() + Swy * Syy_inv * r;
  const Eigen::MatrixXd S_ref = m.weight_cov() - Swy * Syy_inv * Swy.transpose();
  const double ll_ref =
      -0.5 * (n * P * std::log(2 * M_PI) + std::log(Syy.determinant()) + r.dot(Syy_inv * r));

  Eigen::VectorXd mu = m.weight_mean();
  Eigen::MatrixXd S = m.weight_cov();
  double ll = 0.0;
  for (int j = 0; j < n; ++j) ll += promp_condition(m, z(j), Y.row(j).transpose(), R, mu, S);
  EXPECT_LT((mu - mu_ref).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((S - S_ref).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_NEAR(ll, ll_ref, 1e-8);

  // The robot trajectory under the posterior: ψᵀμ_R and ψᵀΣ_RRψ, dense.
  Eigen::VectorXd tm, tv;
  promp_trajectory_at(m, mu, S, 0.42, false, tm, tv);
  Eigen::VectorXd psi(B);
  m.basis().eval(0.42, psi);
  for (int d = 0; d < P + Q; ++d) {
    Eigen::MatrixXd Hd = Eigen::MatrixXd::Zero(1, m.n_weights());
    Hd.block(0, d * B, 1, B) = psi.transpose();
    EXPECT_NEAR(tm(d), (Hd * mu_ref)(0), 1e-9);
    EXPECT_NEAR(tv(d), (Hd * S_ref * Hd.transpose())(0, 0), 1e-9);
  }
}

TEST(Promp, OnlineWithKnownPhaseEqualsBatchConditioning) {
  std::mt19937_64 rng(14);
  const int B = 8, P = 2, Q = 2;
  const Promp m = random_model(B, P, Q, rng);
  PrompOnlineOptions o;
  o.known_duration = 50.0;
  PrompOnline online(m, o);
  const Eigen::MatrixXd Y = randn(6, P, rng);
  const Eigen::MatrixXd R = m.noise_var().head(P).asDiagonal();
  Eigen::VectorXd mu = m.weight_mean();
  Eigen::MatrixXd S = m.weight_cov();
  for (int j = 0; j < 6; ++j) {
    const double t = 9.0 * j;  // the last one beyond the end: phase clamped to 1
    ASSERT_TRUE(online.observe(t, Y.row(j).transpose()));
    promp_condition(m, std::min(t / 50.0, 1.0), Y.row(j).transpose(), R, mu, S);
  }
  PrompCommand c;
  online.command(20.0, c);
  Eigen::VectorXd tm, tv;
  promp_trajectory_at(m, mu, S, 0.4, true, tm, tv);
  for (int q = 0; q < Q; ++q) {
    EXPECT_NEAR(c.mean(q), tm(P + q), 1e-10);
    EXPECT_NEAR(c.sd(q), std::sqrt(tv(P + q)), 1e-10);
  }
  EXPECT_EQ(c.observations, 6);
  EXPECT_NEAR(c.phase, 0.4, 1e-15);
  EXPECT_NEAR(c.scaling, 0.5, 1e-15);
}

TEST(Promp, PhaseEstimationRecoversAKnownTimeScaling) {
  std::mt19937_64 rng(15);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Demonstration> human, robot;
  for (int i = 0; i < 30; ++i) {
    Demonstration h, r;
    synth_pair(100.0 + 15.0 * u(rng), 1.0 + 0.1 * u(rng), 0.1 * u(rng), 0.01, rng, h, r);
    human.push_back(h);
    robot.push_back(r);
  }
  const Promp m = Promp::fit(human, robot);
  ASSERT_NEAR(m.mean_duration(), 100.0, 5.0);
  PrompOnlineOptions o;  // a grid wider than the demonstrations' range: 0.4 … 2.5, 61 points
  o.grid = 61;
  o.min_scaling = 0.4;
  o.max_scaling = 2.5;
  const double step = std::log(o.max_scaling / o.min_scaling) / (o.grid - 1);
  for (double alpha_true : {0.55, 0.8, 1.0, 1.35, 1.9}) {
    PrompOnline online(m, o);
    Demonstration h, r;
    const double T = alpha_true * m.mean_duration();
    synth_pair(T, 1.03, 0.04, 0.01, rng, h, r);
    PrompCommand c;
    const int k_end = static_cast<int>(0.6 * (h.samples() - 1));
    for (int k = 0; k <= k_end; ++k) online.observe(h.time(k), h.position.row(k).transpose());
    online.command(h.time(k_end), c);
    std::printf("[ProMP phase] true scaling %.3f: estimated %.3f (phase %.3f vs 0.600)\n",
                alpha_true, c.scaling, c.phase);
    EXPECT_LT(std::abs(std::log(c.scaling / alpha_true)), 1.5 * step) << alpha_true;
    EXPECT_NEAR(c.phase, 0.6, 0.03);
    // The robot command at 60 %: cos(2π·0.6)·amp − off, within the band.
    const double truth = r.position(k_end, 0);
    EXPECT_LT(std::abs(c.mean(0) - truth), 3.0 * c.sd(0) + 0.02);
  }
  // The default grid spans the demonstrations' range (± 10 %): scalings inside it are found.
  const PrompOnlineOptions def;
  for (double alpha_true : {0.9, 1.12}) {
    PrompOnline online(m, def);
    const double lo = online.scalings()(0), hi = online.scalings()(def.grid - 1);
    EXPECT_NEAR(lo, m.durations().minCoeff() / m.mean_duration() / 1.1, 1e-12);
    EXPECT_NEAR(hi, m.durations().maxCoeff() / m.mean_duration() * 1.1, 1e-12);
    Demonstration h, r;
    synth_pair(alpha_true * m.mean_duration(), 0.97, -0.03, 0.01, rng, h, r);
    for (int k = 0; k <= (h.samples() - 1) / 2; ++k) online.observe(h.time(k), h.position.row(k).transpose());
    PrompCommand c;
    online.command(h.time((h.samples() - 1) / 2), c);
    EXPECT_LT(std::abs(std::log(c.scaling / alpha_true)), 1.5 * std::log(hi / lo) / (def.grid - 1));
  }
}

TEST(Promp, RejectsBadInputAndKeepsItsBelief) {
  std::mt19937_64 rng(16);
  const Promp m = random_model(5, 2, 1, rng);
  EXPECT_THROW(PrompOnline(m, PrompOnlineOptions{}), tandem::Error);  // no durations: give a range
  PrompOnlineOptions ok;
  ok.min_scaling = 0.5;
  ok.max_scaling = 2.0;
  PrompOnline online(m, ok);
  Eigen::Vector2d y(0.1, std::nan(""));
  EXPECT_FALSE(online.observe(1.0, y));
  EXPECT_FALSE(online.observe(-1.0, Eigen::Vector2d(0.1, 0.2)));
  EXPECT_EQ(online.rejected(), 2);
  EXPECT_TRUE((online.log_likelihoods().array() == 0.0).all());
  PrompCommand c;
  online.command(0.0, c);
  EXPECT_EQ(c.observations, 0);
  EXPECT_THROW(online.observe(1.0, Eigen::Vector3d(0, 0, 0)), tandem::Error);
  PrompOnlineOptions bad;
  bad.grid = 0;
  EXPECT_THROW(PrompOnline(m, bad), tandem::Error);
  bad = ok;
  bad.min_scaling = 2.0;
  bad.max_scaling = 1.0;
  EXPECT_THROW(PrompOnline(m, bad), tandem::Error);
  PrompOptions po;
  po.shrinkage = 0.0;
  EXPECT_FALSE(po.validate().empty());
  // Fit: mismatched pair, too few pairs.
  Demonstration h, r;
  synth_pair(50, 1, 0, 0.01, rng, h, r);
  EXPECT_THROW(Promp::fit({h}, {r}), tandem::Error);
  Demonstration r_short = r;
  r_short.time = r.time.head(10);
  r_short.position = r.position.topRows(10);
  EXPECT_THROW(Promp::fit({h, h}, {r, r_short}), tandem::Error);
  EXPECT_THROW(Promp::fit({h, h}, {r}), tandem::Error);
  EXPECT_NO_THROW(Promp::fit({h, h}, {r, r}));
  // Direct constructor: wrong sizes.
  EXPECT_THROW(Promp(PrompBasis(5, 0.6), 2, 1, Eigen::VectorXd::Zero(14), Eigen::MatrixXd::Identity(15, 15),
                     Eigen::VectorXd::Ones(3), 1.0),
               tandem::Error);
}
