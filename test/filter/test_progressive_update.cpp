// The progressive (tempered) measurement update (gp_adf.hpp, ProgressiveUpdate):
//  - for an exactly linear-Gaussian h, n sub-updates with noise n·R equal the single update
//    (the product of the n tempered likelihoods is the full one);
//  - off (or n = 1 by its rule) it is filter::update bit for bit;
//  - on a nonlinear GP h with a wide prior, its posterior is closer to the importance-sampling
//    posterior (prior samples weighted by the GP's predictive likelihood) than the single
//    moment-matched update;
//  - the rule for n, and bad options.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <memory>
#include <random>

#include "filter/gp_reference.hpp"
#include "filter/linear_update.hpp"
#include "tandem/core/error.hpp"
#include "tandem/filter/gp_adf.hpp"

using namespace tandem::filter;
using tandem::gp::GpModel;
using tandem::test::Linear;
using tandem::test::linear_update;


TEST(ProgressiveUpdate, LinearGaussianEqualsTheSingleUpdate) {
  const int D = 4, F = 2;
  std::mt19937_64 rng(71);
  // Any GP of the right dimensions sizes the workspace; its h is not used here.
  const GpAdfModel model(std::make_shared<const GpModel>(tandem::test::make_gp(10, D, D, 1)),
                         std::make_shared<const GpModel>(tandem::test::make_gp(10, D, F, 2)));
  GpAdfWorkspace ws(model);
  Linear L{tandem::test::randn(F, D, rng), tandem::test::randn(F, 1, rng), Eigen::Vector2d(0.01, 0.02)};
  const Eigen::VectorXd m = tandem::test::randn(D, 1, rng);
  const Eigen::MatrixXd P = tandem::test::random_cov(D, 1.0, rng);  // wide against rh: n hits the cap
  const Eigen::VectorXd pi = tandem::test::randn(F, 1, rng);
  const Eigen::MatrixXd Spi = tandem::test::random_cov(F, 0.1, rng);
  Eigen::VectorXd m1(D), mn(D);
  Eigen::MatrixXd P1(D, D), Pn(D, D);
  const StepResult r1 = linear_update(ws, L, m, P, pi, Spi, ProgressiveUpdate{}, m1, P1);
  ASSERT_TRUE(r1.ok());
  EXPECT_EQ(ws.sub_updates, 1);
  // Reference: the conditioning formula with explicit inverses.
  const Eigen::MatrixXd S = L.H * P * L.H.transpose() + Eigen::MatrixXd(L.rh.asDiagonal()) + Spi;
  const Eigen::MatrixXd K = P * L.H.transpose() * S.inverse();
  EXPECT_LE((m1 - (m + K * (pi - L.H * m - L.b))).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LE((P1 - (P - K * S * K.transpose())).cwiseAbs().maxCoeff(), 1e-12);
  for (int cap : {2, 4, 7}) {
    const StepResult rn = linear_update(ws, L, m, P, pi, Spi, ProgressiveUpdate{cap, 1e-3}, mn, Pn);
    ASSERT_TRUE(rn.ok());
    EXPECT_EQ(ws.sub_updates, cap);
    EXPECT_LE((mn - m1).cwiseAbs().maxCoeff(), 1e-10) << cap;
    EXPECT_LE((Pn - P1).cwiseAbs().maxCoeff(), 1e-10) << cap;
    // The reported innovation and likelihood are the plain update's.
    EXPECT_NEAR(rn.log_likelihood, r1.log_likelihood, 1e-12);
    EXPECT_LE((ws.S - S).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LE((ws.mh - (L.H * m + L.b)).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(ProgressiveUpdate, RuleForTheNumberOfSubUpdates) {
  const int D = 2, F = 1;
  const GpAdfModel model(std::make_shared<const GpModel>(tandem::test::make_gp(10, D, D, 3)),
                         std::make_shared<const GpModel>(tandem::test::make_gp(10, D, F, 4)));
  GpAdfWorkspace ws(model);
  Linear L{Eigen::RowVector2d(1.0, 0.0), Eigen::VectorXd::Zero(1), Eigen::VectorXd::Constant(1, 0.5)};
  const Eigen::VectorXd m = Eigen::Vector2d(0.2, -0.1), pi = Eigen::VectorXd::Constant(1, 0.3);
  const Eigen::MatrixXd Spi = Eigen::MatrixXd::Constant(1, 1, 0.5);  // R = 0.5 + 0.5 = 1
  Eigen::VectorXd mo(D);
  Eigen::MatrixXd Po(D, D);
  // S = P_00 + 1; q = S / R. n = min(cap, max(1, ⌈q / ratio⌉)).
  struct Case {
    double p00, ratio;
    int cap, n;
  };
  for (const Case c : {Case{0.5, 4.0, 4, 1}, Case{7.0, 4.0, 4, 2}, Case{7.1, 4.0, 4, 3}, Case{100.0, 4.0, 4, 4},
                       Case{100.0, 4.0, 64, 26}, Case{3.0, 1.0, 8, 4}}) {
    Eigen::MatrixXd P = Eigen::MatrixXd::Identity(D, D);
    P(0, 0) = c.p00;
    ASSERT_TRUE(linear_update(ws, L, m, P, pi, Spi, ProgressiveUpdate{c.cap, c.ratio}, mo, Po).ok());
    EXPECT_EQ(ws.sub_updates, c.n) << "P00 " << c.p00 << " ratio " << c.ratio << " cap " << c.cap;
  }
}

TEST(ProgressiveUpdate, OffOrOneSubUpdateIsTheUpdateBitForBit) {
  const int D = 3, F = 2;
  auto f = std::make_shared<const GpModel>(tandem::test::make_gp(20, D, D, 5));
  auto h = std::make_shared<const GpModel>(tandem::test::make_gp(25, D, F, 6));
  GpAdfModel plain(f, h), prog(f, h);
  prog.set_progressive(ProgressiveUpdate{4, 1e6});  // a huge ratio: always n = 1
  GpAdfWorkspace ws(plain);
  std::mt19937_64 rng(7);
  const Eigen::VectorXd m = 0.3 * tandem::test::randn(D, 1, rng), pi = 0.5 * tandem::test::randn(F, 1, rng);
  const Eigen::MatrixXd P = tandem::test::random_cov(D, 0.4, rng), Spi = tandem::test::random_cov(F, 0.2, rng);
  Eigen::VectorXd ma(D), mb(D), mc(D);
  Eigen::MatrixXd Pa(D, D), Pb(D, D), Pc(D, D);
  const StepResult a = update(plain, ws, m, P, pi, Spi, ma, Pa);
  const StepResult b = update(prog, ws, m, P, pi, Spi, mb, Pb);
  const StepResult c = update_progressive(plain, ws, m, P, pi, Spi, mc, Pc, ProgressiveUpdate{});
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(ws.sub_updates, 1);
  EXPECT_TRUE(ma == mb && Pa == Pb && ma == mc && Pa == Pc);
  EXPECT_EQ(a.log_likelihood, b.log_likelihood);
  // step() follows the model's setting: with n > 1 it differs from the plain step (nonlinear h).
  prog.set_progressive(ProgressiveUpdate{4, 1e-3});
  Eigen::VectorXd m1 = m, m2 = m;
  Eigen::MatrixXd P1 = P, P2 = P;
  ASSERT_TRUE(step(plain, ws, m1, P1, pi, Spi).ok());
  ASSERT_TRUE(step(prog, ws, m2, P2, pi, Spi).ok());
  EXPECT_EQ(ws.sub_updates, 4);
  EXPECT_GT((m1 - m2).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_THROW(prog.set_progressive(ProgressiveUpdate{0, 4.0}), tandem::Error);
  EXPECT_THROW(prog.set_progressive(ProgressiveUpdate{65, 4.0}), tandem::Error);
  EXPECT_THROW(prog.set_progressive(ProgressiveUpdate{4, 0.0}), tandem::Error);
  EXPECT_THROW(prog.set_progressive(ProgressiveUpdate{4, std::nan("")}), tandem::Error);
  EXPECT_THROW(update_progressive(plain, ws, m, P, pi, Spi, mc, Pc, ProgressiveUpdate{2, -1.0}), tandem::Error);
}

// A 1-D state seen through a nonlinear GP h (trained on a saturating curve) from a wide prior:
// the importance-sampling posterior (prior samples weighted by N(π; μ_h(x), v_h(x) + σ_n²))
// against the single update and the progressive one.
TEST(ProgressiveUpdate, NonlinearWidePriorCloserToImportanceSampling) {
  const int N = 40;
  Eigen::MatrixXd X(N, 1), Y(N, 1);
  for (int i = 0; i < N; ++i) {
    X(i, 0) = -4.0 + 8.0 * i / (N - 1);
    Y(i, 0) = std::tanh(1.5 * X(i, 0)) + 0.3 * X(i, 0);
  }
  tandem::gp::GpHyper hy;
  hy.log_ell = Eigen::MatrixXd::Constant(1, 1, std::log(0.8));
  hy.log_sf = Eigen::VectorXd::Constant(1, std::log(1.0));
  hy.log_sn = Eigen::VectorXd::Constant(1, std::log(0.05));
  auto h = std::make_shared<const GpModel>(X, Y, hy, Eigen::VectorXd::Zero(1));
  auto f = std::make_shared<const GpModel>(tandem::test::make_gp(10, 1, 1, 8));
  const GpAdfModel model(f, h);
  GpAdfWorkspace ws(model);
  const Eigen::VectorXd m = Eigen::VectorXd::Constant(1, -0.3);
  const Eigen::MatrixXd P = Eigen::MatrixXd::Constant(1, 1, 1.2 * 1.2);
  const Eigen::MatrixXd Spi = Eigen::MatrixXd::Zero(1, 1);
  // Importance sampling on a fine quadrature grid (1-D: deterministic and exact to ~1e-6).
  const int G = 4001;
  Eigen::MatrixXd xs(1, G);
  for (int g = 0; g < G; ++g) xs(0, g) = m(0) - 7.0 * 1.2 + 14.0 * 1.2 * g / (G - 1);
  Eigen::MatrixXd mu, var;
  tandem::test::eval_points(*h, xs, mu, var);
  int improved = 0, cases = 0;
  for (double obs : {0.9, 1.1, -0.6, 0.3}) {
    double w = 0, s1 = 0, s2 = 0;
    for (int g = 0; g < G; ++g) {
      const double x = xs(0, g), v = std::max(0.0, var(0, g)) + h->noise_var(0);
      const double lw = -0.5 * (x - m(0)) * (x - m(0)) / P(0, 0) - 0.5 * (obs - mu(0, g)) * (obs - mu(0, g)) / v -
                        0.5 * std::log(v);
      const double wg = std::exp(lw);
      w += wg;
      s1 += wg * x;
      s2 += wg * x * x;
    }
    const double mean = s1 / w, vr = s2 / w - mean * mean;
    const Eigen::VectorXd pi = Eigen::VectorXd::Constant(1, obs);
    Eigen::VectorXd m1(1), mn(1);
    Eigen::MatrixXd P1(1, 1), Pn(1, 1);
    ASSERT_TRUE(update(model, ws, m, P, pi, Spi, m1, P1).ok());
    ASSERT_TRUE(update_progressive(model, ws, m, P, pi, Spi, mn, Pn, ProgressiveUpdate{8, 4.0}).ok());
    EXPECT_GT(ws.sub_updates, 1);
    // KL(IS ‖ approximation) of the two Gaussians.
    auto kl = [&](double ma, double va) {
      return 0.5 * (vr / va + (ma - mean) * (ma - mean) / va - 1.0 + std::log(va / vr));
    };
    const double k1 = kl(m1(0), P1(0, 0)), kn = kl(mn(0), Pn(0, 0));
    std::printf("pi %+.2f: IS mean %+.4f sd %.4f | single %+.4f %.4f KL %.4f | progressive (%d) %+.4f %.4f KL %.4f\n",
                obs, mean, std::sqrt(vr), m1(0), std::sqrt(P1(0, 0)), k1, ws.sub_updates, mn(0),
                std::sqrt(Pn(0, 0)), kn);
    ++cases;
    if (kn < k1) ++improved;
    EXPECT_LT(kn, k1) << "pi " << obs;
  }
  EXPECT_EQ(improved, cases);
}
