// Laplace GP classification against independent references (math-spec §13.6, §13.7, §13.4):
// the Newton mode against L-BFGS on the same objective, (C5)/(C6) against dense formulas, the
// logistic–Gaussian approximations against adaptive quadrature, the evidence gradient against
// finite differences.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <LBFGS.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <random>

#include "tandem/core/error.hpp"
#include "tandem/gp/jitter_cholesky.hpp"
#include "tandem/recognise/laplace_gpc.hpp"
#include "test_util.hpp"

namespace {

using namespace tandem::recognise;

double sigmoid(double z) { return 1.0 / (1.0 + std::exp(-z)); }

// Two overlapping classes in 2-D, labels from a noisy linear rule.
void toy_data(int n, unsigned seed, Eigen::MatrixXd& X, Eigen::VectorXd& l) {
  std::mt19937_64 rng(seed);
  X = tandem::test::randn(n, 2, rng);
  const Eigen::MatrixXd e = tandem::test::randn(n, 1, rng);
  l.resize(n);
  for (int i = 0; i < n; ++i) l(i) = X(i, 0) + 0.5 * X(i, 1) + 0.4 * e(i, 0) > 0.0 ? 1.0 : -1.0;
}

GpcHyper hyper2(double ell0, double ell1, double sf) {
  GpcHyper h;
  h.log_ell = Eigen::Vector2d(std::log(ell0), std::log(ell1));
  h.log_sf = std::log(sf);
  return h;
}

Eigen::MatrixXd gram_with_jitter(const Eigen::MatrixXd& X, const GpcHyper& h) {
  Eigen::MatrixXd K = gpc_gram(X, X, h);
  K.diagonal().array() += kGpcJitter * std::exp(2.0 * h.log_sf);
  return K;
}

// Adaptive Simpson on [a, b] to an absolute tolerance.
double simpson(const std::function<double(double)>& f, double a, double b, double fa, double fm,
               double fb, double whole, double tol, int depth) {
  const double m = 0.5 * (a + b), lm = 0.5 * (a + m), rm = 0.5 * (m + b);
  const double flm = f(lm), frm = f(rm);
  const double left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
  const double right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
  const double diff = left + right - whole;
  if (depth <= 0 || std::abs(diff) <= 15.0 * tol) return left + right + diff / 15.0;
  return simpson(f, a, m, fa, flm, fm, left, 0.5 * tol, depth - 1) +
         simpson(f, m, b, fm, frm, fb, right, 0.5 * tol, depth - 1);
}

// ∫σ(z) N(z | μ, V) dz by adaptive quadrature over μ ± 14√V (the Gaussian tails beyond carry
// < 1e-44); V = 0 gives σ(μ).
double logistic_gaussian_quadrature(double mu, double V) {
  if (V == 0.0) return sigmoid(mu);
  const double s = std::sqrt(V);
  auto f = [&](double z) {
    const double u = (z - mu) / s;
    return sigmoid(z) * std::exp(-0.5 * u * u) / (s * std::sqrt(2.0 * M_PI));
  };
  const double a = mu - 14.0 * s, b = mu + 14.0 * s, m = 0.5 * (a + b);
  const double fa = f(a), fm = f(m), fb = f(b);
  return simpson(f, a, b, fa, fm, fb, (b - a) / 6.0 * (fa + 4.0 * fm + fb), 1e-13, 60);
}

}  // namespace

TEST(LaplaceGpc, NewtonModeMatchesLbfgsOnTheSameObjective) {
  Eigen::MatrixXd X;
  Eigen::VectorXd l;
  toy_data(40, 3, X, l);
  for (double sf : {1.0, 4.0, 20.0, 100.0}) {
    const GpcHyper h = hyper2(0.8, 1.5, sf);
    const Eigen::MatrixXd K = gram_with_jitter(X, h);
    const LaplaceMode m = laplace_mode(K, l);
    ASSERT_TRUE(m.converged) << "sf " << sf;

    // −Ψ in the whitened variable φ = L_K u (L_K the Cholesky factor of K):
    // −log p(l | L_K u) + ½uᵀu, gradient −L_Kᵀ(t − σ(φ)) + u. A generic L-BFGS, run to a
    // gradient norm of 1e-11.
    const tandem::gp::JitterCholesky fk = tandem::gp::jitter_cholesky(K);
    ASSERT_TRUE(fk.ok);
    ASSERT_EQ(fk.jitter, 0.0);
    const Eigen::MatrixXd LK = fk.llt.matrixL();
    auto f = [&](const Eigen::VectorXd& u, Eigen::VectorXd& g) {
      const Eigen::VectorXd phi = LK * u;
      Eigen::VectorXd r(phi.size());
      double v = 0.5 * u.squaredNorm();
      for (Eigen::Index i = 0; i < phi.size(); ++i) {
        const double z = l(i) * phi(i);
        v += z > 0 ? std::log1p(std::exp(-z)) : -z + std::log1p(std::exp(z));
        r(i) = 0.5 * (l(i) + 1.0) - sigmoid(phi(i));
      }
      g = u - LK.transpose() * r;
      return v;
    };
    // Keep the point with the smallest gradient norm: near the optimum the line search gives up
    // once −Ψ no longer resolves the decrease, after the gradient is already tiny.
    Eigen::VectorXd best_u = Eigen::VectorXd::Zero(X.rows());
    double best_gnorm = std::numeric_limits<double>::infinity();
    auto tracked = [&](const Eigen::VectorXd& uu, Eigen::VectorXd& g) {
      const double v = f(uu, g);
      if (g.norm() < best_gnorm) {
        best_gnorm = g.norm();
        best_u = uu;
      }
      return v;
    };
    LBFGSpp::LBFGSParam<double> param;
    param.epsilon = 1e-12;
    param.epsilon_rel = 0.0;
    param.past = 0;
    param.max_iterations = 5000;
    param.max_linesearch = 100;
    LBFGSpp::LBFGSSolver<double> solver(param);
    Eigen::VectorXd u = Eigen::VectorXd::Zero(X.rows());
    double fx = 0.0;
    try {
      solver.minimize(tracked, u, fx);
    } catch (const std::exception&) {
      // the line search could not resolve a further decrease; best_u stands
    }
    u = best_u;
    Eigen::VectorXd gu;
    fx = f(u, gu);
    const Eigen::VectorXd phi_lbfgs = LK * u;
    const double diff = (phi_lbfgs - m.phi).cwiseAbs().maxCoeff();
    std::printf("sf %5.1f: Newton %d steps, %d halvings; L-BFGS gradient norm %.1e; "
                "max |phi_Newton - phi_LBFGS| = %.2e\n", sf, m.iterations, m.halvings, best_gnorm, diff);
    // The reference is only as exact as its gradient: −Ψ(u) is 1-strongly convex in u (the ½|u|²
    // term plus a convex likelihood), so |u − u*| ≤ |∇| and |φ − φ*|∞ ≤ ‖L_K‖₂ |∇| ≤ ‖L_K‖_F |∇|
    // (how far L-BFGS gets depends on the CPU's rounding: 1.1e-6 at sf 100 on an AMD EPYC).
    EXPECT_LT(diff, std::max(1e-6, 1e-9 + LK.norm() * best_gnorm));
    // −Ψ at the Newton mode is not above L-BFGS's value (both minimise the same function).
    Eigen::VectorXd g;
    const Eigen::VectorXd u_newton = fk.llt.matrixL().solve(m.phi);
    EXPECT_LE(f(u_newton, g), fx + 1e-10);
    // Stationarity (C4): φ̂ = K ∇log p(l | φ̂).
    EXPECT_LT((m.phi - K * m.grad).cwiseAbs().maxCoeff(), 1e-8);
  }
}

TEST(LaplaceGpc, EvidenceAndPredictiveVarianceMatchDenseFormulas) {
  Eigen::MatrixXd X;
  Eigen::VectorXd l;
  toy_data(30, 7, X, l);
  const GpcHyper h = hyper2(0.7, 1.2, 2.5);
  const Eigen::MatrixXd K = gram_with_jitter(X, h);
  const LaplaceGpc gpc(X, l, h);
  const LaplaceMode& m = gpc.mode();
  const Eigen::Index N = X.rows();
  Eigen::VectorXd W(N);
  for (Eigen::Index i = 0; i < N; ++i) W(i) = sigmoid(m.phi(i)) * (1.0 - sigmoid(m.phi(i)));
  // (C5) dense: −½φ̂ᵀK⁻¹φ̂ + log p(l|φ̂) − ½ log|I + KW|.
  const Eigen::MatrixXd Kinv = K.llt().solve(Eigen::MatrixXd::Identity(N, N));
  const Eigen::MatrixXd IKW = Eigen::MatrixXd::Identity(N, N) + K * W.asDiagonal();
  const double logdet = std::log(std::abs(IKW.partialPivLu().determinant()));
  const double dense = -0.5 * m.phi.dot(Kinv * m.phi) + log_likelihood(l, m.phi) - 0.5 * logdet;
  EXPECT_NEAR(m.log_evidence, dense, 1e-8 * std::abs(dense));

  // (C6) at test points: μ = k_*ᵀK⁻¹φ̂, V = k_** − k_*ᵀ(K + W⁻¹)⁻¹k_*; paper eq. 23's
  // k_** − k_*ᵀ(K⁻¹ + W)⁻¹k_* is a different number.
  std::mt19937_64 rng(11);
  const Eigen::MatrixXd Xs = tandem::test::randn(5, 2, rng);
  GpcWorkspace ws(gpc.n());
  const Eigen::MatrixXd KWinv = K + Eigen::MatrixXd(W.cwiseInverse().asDiagonal());
  const Eigen::MatrixXd H = Kinv + Eigen::MatrixXd(W.asDiagonal());
  double max_paper_gap = 0.0;
  for (int s = 0; s < 5; ++s) {
    const Eigen::VectorXd x = Xs.row(s).transpose();
    const Eigen::VectorXd ks = gpc_gram(X, Xs.row(s), h).col(0);
    const double kss = std::exp(2.0 * h.log_sf);
    double mu = 0.0, V = 0.0;
    gpc.predict_latent(x, ws, mu, V);
    EXPECT_NEAR(mu, ks.dot(Kinv * m.phi), 1e-6 * (1.0 + std::abs(mu)));
    const double V_dense = kss - ks.dot(KWinv.llt().solve(ks));
    EXPECT_NEAR(V, V_dense, 1e-8 * kss);
    const double V_paper = kss - ks.dot(H.llt().solve(ks));
    max_paper_gap = std::max(max_paper_gap, std::abs(V_paper - V_dense));
    EXPECT_NEAR(gpc.probability(x, ws), logistic_gaussian(mu, V), 1e-15);
  }
  std::printf("largest |V(paper eq. 23) - V(C6)| over 5 test points: %.3f\n", max_paper_gap);
  EXPECT_GT(max_paper_gap, 1e-3);
}

TEST(LaplaceGpc, FarFromTheDataTheLatentRevertsToThePrior) {
  Eigen::MatrixXd X;
  Eigen::VectorXd l;
  toy_data(20, 5, X, l);
  const GpcHyper h = hyper2(0.5, 0.5, 3.0);
  const LaplaceGpc gpc(X, l, h);
  GpcWorkspace ws(gpc.n());
  double mu = 1.0, V = 0.0;
  gpc.predict_latent(Eigen::Vector2d(50.0, -50.0), ws, mu, V);
  EXPECT_NEAR(mu, 0.0, 1e-12);
  EXPECT_NEAR(V, 9.0, 1e-9);
  EXPECT_NEAR(gpc.probability(Eigen::Vector2d(50.0, -50.0), ws), 0.5, 1e-12);
  EXPECT_TRUE(std::isnan(gpc.probability(Eigen::Vector2d(NAN, 0.0), ws)));
}

TEST(LaplaceGpc, ProbabilityWithinTheStatedBoundOfAdaptiveQuadrature) {
  // The reference itself: by symmetry η(0, V) = ½, and η(μ, V) + η(−μ, V) = 1.
  for (double V : {0.3, 10.0, 100.0}) {
    EXPECT_NEAR(logistic_gaussian_quadrature(0.0, V), 0.5, 1e-12);
    EXPECT_NEAR(logistic_gaussian_quadrature(2.0, V) + logistic_gaussian_quadrature(-2.0, V), 1.0, 1e-12);
  }
  double max_mackay = 0.0, max_probit = 0.0, at_mu = 0.0, at_V = 0.0;
  for (int i = 0; i <= 48; ++i) {
    const double mu = -6.0 + 0.25 * i;
    for (int k = 0; k <= 60; ++k) {
      // V on 0 and a log grid 1e-3 … 100, plus a fine stretch around the MacKay maximum.
      const double V = k == 0 ? 0.0 : (k <= 40 ? std::pow(10.0, -3.0 + 5.0 * (k - 1) / 39.0)
                                               : 8.0 + 0.2 * (k - 41));
      const double ref = logistic_gaussian_quadrature(mu, V);
      const double em = std::abs(logistic_gaussian(mu, V, ProbabilityApprox::mackay) - ref);
      const double ep = std::abs(logistic_gaussian(mu, V, ProbabilityApprox::probit) - ref);
      if (em > max_mackay) {
        max_mackay = em;
        at_mu = mu;
        at_V = V;
      }
      max_probit = std::max(max_probit, ep);
    }
  }
  std::printf("max |error| over mu in [-6, 6], V in [0, 100]: MacKay %.5f (mu %.2f, V %.2f; bound "
              "%.4f), probit %.5f (bound %.4f)\n",
              max_mackay, at_mu, at_V, kMackayErrorBound, max_probit, kProbitErrorBound);
  EXPECT_LE(max_mackay, kMackayErrorBound);
  EXPECT_LE(max_probit, kProbitErrorBound);
  EXPECT_GT(max_mackay, 0.8 * kMackayErrorBound);  // the bound is tight, not a loose guess
  // The closed forms of (C7), to rounding.
  for (double mu : {-3.0, 0.4, 5.0})
    for (double V : {0.0, 2.0, 70.0}) {
      EXPECT_NEAR(logistic_gaussian(mu, V), sigmoid(mu / std::sqrt(1.0 + M_PI * V / 8.0)), 1e-15);
      EXPECT_NEAR(logistic_gaussian(mu, V, ProbabilityApprox::probit),
                  0.5 * std::erfc(-mu / std::sqrt(8.0 / M_PI + V) / std::sqrt(2.0)), 1e-15);
    }
  EXPECT_EQ(logistic_gaussian(1.0, -1e-9), logistic_gaussian(1.0, 0.0));  // V clamped at 0
}

TEST(LaplaceGpc, EvidenceGradientMatchesFiniteDifferences) {
  std::mt19937_64 rng(21);
  Eigen::MatrixXd X0;
  Eigen::VectorXd l;
  toy_data(25, 9, X0, l);
  Eigen::MatrixXd X(25, 3);
  X << X0, tandem::test::randn(25, 1, rng);
  GpcHyper h;
  h.log_ell = Eigen::Vector3d(std::log(0.9), std::log(1.7), std::log(0.6));
  for (double sf : {0.8, 3.0}) {
    h.log_sf = std::log(sf);
    Eigen::VectorXd g;
    const double lq = laplace_log_evidence(X, l, h, &g);
    ASSERT_TRUE(std::isfinite(lq));
    ASSERT_EQ(g.size(), 4);
    for (int j = 0; j < 4; ++j) {
      const double eps = 1e-5;
      GpcHyper hp = h, hm = h;
      if (j < 3) {
        hp.log_ell(j) += eps;
        hm.log_ell(j) -= eps;
      } else {
        hp.log_sf += eps;
        hm.log_sf -= eps;
      }
      const double fd = (laplace_log_evidence(X, l, hp, nullptr) -
                         laplace_log_evidence(X, l, hm, nullptr)) / (2.0 * eps);
      std::printf("sf %.1f, d log q / d theta_%d: analytic %+.8f, central difference %+.8f\n", sf,
                  j, g(j), fd);
      EXPECT_NEAR(g(j), fd, 1e-6 * (1.0 + std::abs(fd)));
    }
  }
}

TEST(LaplaceGpc, ImplicitTermMatters) {
  // With the mode held fixed (explicit term only) the gradient would be wrong: the implicit
  // term is the difference between the full analytic gradient and FD at a fixed mode.
  Eigen::MatrixXd X;
  Eigen::VectorXd l;
  toy_data(25, 4, X, l);
  GpcHyper h = hyper2(0.8, 0.8, 4.0);
  Eigen::VectorXd g;
  laplace_log_evidence(X, l, h, &g);
  const Eigen::MatrixXd K = gram_with_jitter(X, h);
  const LaplaceMode m = laplace_mode(K, l);
  // Fixed-mode evidence as a function of log α.
  auto fixed = [&](double log_sf) {
    GpcHyper hh = h;
    hh.log_sf = log_sf;
    const Eigen::MatrixXd Kh = gram_with_jitter(X, hh);
    Eigen::VectorXd sw = m.w_sqrt;
    Eigen::MatrixXd B = sw.asDiagonal() * Kh * sw.asDiagonal();
    B.diagonal().array() += 1.0;
    const double half_logdet = 0.5 * std::log(B.determinant());
    return -0.5 * m.phi.dot(Kh.llt().solve(m.phi)) + log_likelihood(l, m.phi) - half_logdet;
  };
  const double eps = 1e-5;
  const double explicit_only = (fixed(h.log_sf + eps) - fixed(h.log_sf - eps)) / (2 * eps);
  std::printf("d log q / d log alpha: full %.6f, explicit term alone %.6f\n", g(2), explicit_only);
  EXPECT_GT(std::abs(g(2) - explicit_only), 1e-3);
}

TEST(LaplaceGpc, TrainingRaisesTheEvidenceAndClassifies) {
  Eigen::MatrixXd X;
  Eigen::VectorXd l;
  toy_data(40, 13, X, l);
  const GpcHyper h0 = hyper2(1.0, 1.0, 2.0);
  const double lq0 = laplace_log_evidence(X, l, h0, nullptr);
  GpcTrainReport rep;
  const LaplaceGpc gpc = train_gpc(X, l, Eigen::VectorXi(), GpcTrainOptions{}, &rep);
  std::printf("evidence: start %.4f, trained %.4f (%d L-BFGS iterations, %d evaluations)\n", lq0,
              rep.log_evidence, rep.iterations, rep.evaluations);
  EXPECT_GT(rep.log_evidence, lq0);
  // Held-out points from the noise-free rule: most are on the right side.
  std::mt19937_64 rng(99);
  const Eigen::MatrixXd Xs = tandem::test::randn(200, 2, rng);
  GpcWorkspace ws(gpc.n());
  int right = 0;
  for (int i = 0; i < 200; ++i) {
    const double p = gpc.probability(Xs.row(i).transpose(), ws);
    right += (p > 0.5) == (Xs(i, 0) + 0.5 * Xs(i, 1) > 0.0);
  }
  std::printf("held-out toy points on the right side: %d / 200\n", right);
  EXPECT_GE(right, 170);
  // Tied length-scales: one group.
  const LaplaceGpc tied = train_gpc(X, l, Eigen::VectorXi::Zero(2));
  EXPECT_EQ(tied.hyper().log_ell(0), tied.hyper().log_ell(1));
}

TEST(LaplaceGpc, BadInputsAreRejected) {
  Eigen::MatrixXd X;
  Eigen::VectorXd l;
  toy_data(10, 1, X, l);
  const GpcHyper h = hyper2(1.0, 1.0, 1.0);
  Eigen::VectorXd bad = l;
  bad(3) = 0.0;
  EXPECT_THROW(LaplaceGpc(X, bad, h), tandem::Error);
  Eigen::MatrixXd Xn = X;
  Xn(2, 1) = NAN;
  EXPECT_THROW(LaplaceGpc(Xn, l, h), tandem::Error);
  EXPECT_THROW(LaplaceGpc(X, l.head(9), h), tandem::Error);
  EXPECT_THROW(train_gpc(X, Eigen::VectorXd::Ones(10)), tandem::Error);  // one class only
  EXPECT_THROW(train_gpc(X, l, Eigen::VectorXi::Constant(2, 1)), tandem::Error);  // bad groups
}
