// GP movement primitives (math-spec §4): the joint Gram (D5), the likelihood and its gradient,
// exactness of collapsing demonstrations, (D6)–(D8) against finite differences, the analytic
// sin/cos case, the value of velocity observations, and real UCI pen trajectories.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "tandem/core/error.hpp"
#include "tandem/gp/se_ard_kernel.hpp"
#include "tandem/learn/gpmp.hpp"
#include "test_util.hpp"

using namespace tandem::learn;
using namespace tandem::io;

namespace {

GpmpObservations make_obs(int np, int nd, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  GpmpObservations o;
  o.pos_phase.resize(np);
  o.vel_phase.resize(nd);
  for (int i = 0; i < np; ++i) o.pos_phase(i) = u(rng);
  for (int i = 0; i < nd; ++i) o.vel_phase(i) = u(rng);
  o.pos_value = (6.0 * o.pos_phase.array()).sin().matrix();
  o.vel_value = (6.0 * (6.0 * o.vel_phase.array()).cos()).matrix();
  o.pos_weight = Eigen::VectorXd::Ones(np);
  o.vel_weight = Eigen::VectorXd::Constant(nd, 2.0);
  return o;
}

const GpmpHyper kHyper{std::log(0.2), std::log(1.1), std::log(0.05), std::log(0.3)};

// A demonstration of sin(2πs) over one second, sampled at n points, with exact velocities.
Demonstration sine_demo(int n, bool with_velocity) {
  Demonstration d;
  d.source = "sine";
  d.dofs = {"q"};
  d.time = Eigen::VectorXd::LinSpaced(n, 0.0, 1.0);
  d.position = (2 * M_PI * d.time.array()).sin().matrix();
  d.velocity = (2 * M_PI * (2 * M_PI * d.time.array()).cos()).matrix();
  d.velocity_from_data = with_velocity;
  return d;
}

}  // namespace

TEST(Gpmp, GramBlocksMatchKernelDerivatives) {
  std::mt19937_64 rng(1);
  const GpmpObservations o = make_obs(5, 4, rng);
  const Eigen::MatrixXd K = gpmp_gram(kHyper, o, false);
  const tandem::gp::ScalarSeKernel k{0.2, 1.1 * 1.1};
  EXPECT_TRUE(K.isApprox(K.transpose(), 0.0));
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 4; ++j)  // upper-right: Cov[f(t_i), f'(t^d_j)] = k_fd (D2)
      EXPECT_NEAR(K(i, 5 + j), k.fd(o.pos_phase(i), o.vel_phase(j)), 1e-14);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(K(5 + i, 5 + j), k.dd(o.vel_phase(i), o.vel_phase(j)), 1e-12);
  const Eigen::MatrixXd Kn = gpmp_gram(kHyper, o, true);
  EXPECT_NEAR(Kn(0, 0) - K(0, 0), 0.05 * 0.05, 1e-13);
  EXPECT_NEAR(Kn(6, 6) - K(6, 6), 0.3 * 0.3 / 2.0, 1e-13);  // weight 2
}

TEST(Gpmp, LikelihoodGradientMatchesFiniteDifferences) {
  std::mt19937_64 rng(2);
  const GpmpObservations o = make_obs(12, 10, rng);
  const GpmpScatter sc{3.0, 1.2, 0.04, 2.0, 0.7, 0.5};
  Eigen::Vector4d g;
  gpmp_nlml(kHyper, 0.1, o, sc, &g);
  const double th0[4] = {kHyper.log_ell, kHyper.log_sf, kHyper.log_sn_pos, kHyper.log_sn_vel};
  for (int i = 0; i < 4; ++i) {
    double tp[4], tm[4];
    std::copy(th0, th0 + 4, tp);
    std::copy(th0, th0 + 4, tm);
    const double h = 1e-6;
    tp[i] += h;
    tm[i] -= h;
    const double fd = (gpmp_nlml({tp[0], tp[1], tp[2], tp[3]}, 0.1, o, sc, nullptr) -
                       gpmp_nlml({tm[0], tm[1], tm[2], tm[3]}, 0.1, o, sc, nullptr)) / (2 * h);
    EXPECT_NEAR(g(i), fd, 1e-6 * std::max(1.0, std::abs(fd))) << "parameter " << i;
  }
}

TEST(Gpmp, CollapsedDemonstrationsGiveTheExactLikelihood) {
  // R = 3 noisy copies at each phase, as separate observations vs collapsed into their mean.
  std::mt19937_64 rng(9);
  std::normal_distribution<double> n(0.0, 0.1);
  const Eigen::VectorXd ph = Eigen::VectorXd::LinSpaced(6, 0.0, 1.0);
  const int R = 3, G = 6;
  GpmpObservations full, col;
  full.pos_phase.resize(R * G);
  full.pos_value.resize(R * G);
  full.vel_phase.resize(R * G);
  full.vel_value.resize(R * G);
  col.pos_phase = col.vel_phase = ph;
  col.pos_value = col.vel_value = Eigen::VectorXd::Zero(G);
  GpmpScatter sc;
  for (int g = 0; g < G; ++g) {
    for (int r = 0; r < R; ++r) {
      full.pos_phase(g * R + r) = full.vel_phase(g * R + r) = ph(g);
      full.pos_value(g * R + r) = std::sin(3 * ph(g)) + n(rng);
      full.vel_value(g * R + r) = 3 * std::cos(3 * ph(g)) + n(rng);
    }
    col.pos_value(g) = full.pos_value.segment(g * R, R).mean();
    col.vel_value(g) = full.vel_value.segment(g * R, R).mean();
    sc.ss_pos += (full.pos_value.segment(g * R, R).array() - col.pos_value(g)).square().sum();
    sc.ss_vel += (full.vel_value.segment(g * R, R).array() - col.vel_value(g)).square().sum();
  }
  full.pos_weight = full.vel_weight = Eigen::VectorXd::Ones(R * G);
  col.pos_weight = col.vel_weight = Eigen::VectorXd::Constant(G, R);
  sc.extra_pos = sc.extra_vel = G * (R - 1);
  sc.log_w_pos = sc.log_w_vel = G * std::log(double(R));
  // Full data has duplicate inputs: use noise large enough that K̃ is well conditioned.
  const GpmpHyper h{std::log(0.3), std::log(1.0), std::log(0.1), std::log(0.2)};
  Eigen::Vector4d g_full, g_col;
  const double a = gpmp_nlml(h, 0.2, full, {}, &g_full);
  const double b = gpmp_nlml(h, 0.2, col, sc, &g_col);
  EXPECT_NEAR(a, b, 1e-8 * std::abs(a));
  EXPECT_LT((g_full - g_col).norm(), 1e-7 * g_full.norm());
  // And the same posterior.
  const GpmpDof pf(h, 0.2, full), pc(h, 0.2, col);
  const PhasePrediction qf = pf.predict(0.37), qc = pc.predict(0.37);
  EXPECT_NEAR(qf.pos, qc.pos, 1e-9);
  EXPECT_NEAR(qf.vel_var, qc.vel_var, 1e-9);
}

TEST(Gpmp, VelocityAndCovarianceAreDerivativesOfThePosition) {
  // (D7) = d/ds of (D6)'s mean; (D8): d/ds var(s) = 2 Cov[f(s), f'(s)].
  std::mt19937_64 rng(4);
  const GpmpDof gp(kHyper, 0.3, make_obs(8, 7, rng));
  const double h = 1e-5;
  for (double s : {0.05, 0.3, 0.61, 0.95}) {
    const PhasePrediction p = gp.predict(s), a = gp.predict(s + h), b = gp.predict(s - h);
    EXPECT_NEAR(p.vel, (a.pos - b.pos) / (2 * h), 1e-6 * std::max(1.0, std::abs(p.vel)));
    EXPECT_NEAR(2 * p.pos_vel_cov, (a.pos_var - b.pos_var) / (2 * h), 1e-6);
    EXPECT_GE(p.pos_var, 0.0);
    EXPECT_GE(p.vel_var, 0.0);
  }
}

TEST(Gpmp, RecoversSineAndCosine) {
  // y = sin(2πt), y' = 2π cos(2πt) on one second: fit hyper-parameters, then check inside.
  const MovementPrimitive mp = MovementPrimitive::fit({sine_demo(40, true)});
  const Retrieval r = mp.retrieve(51);
  double max_pos = 0, max_vel = 0;
  for (int k = 1; k < 50; ++k) {
    max_pos = std::max(max_pos, std::abs(r.pos(k, 0) - std::sin(2 * M_PI * r.time(k))));
    max_vel = std::max(max_vel, std::abs(r.vel(k, 0) - 2 * M_PI * std::cos(2 * M_PI * r.time(k))));
  }
  std::printf("sin/cos: max position error %.2e, max velocity error %.2e (rad/s scale 6.28)\n",
              max_pos, max_vel);
  EXPECT_LT(max_pos, 2e-3);
  EXPECT_LT(max_vel, 2e-2);

  // Derivative observations only, plus one position at s = 0: the integral is recovered.
  GpmpObservations o;
  o.pos_phase = Eigen::VectorXd::Zero(1);
  o.pos_value = Eigen::VectorXd::Zero(1);
  o.pos_weight = Eigen::VectorXd::Ones(1);
  o.vel_phase = Eigen::VectorXd::LinSpaced(30, 0.0, 1.0);
  o.vel_value = (2 * M_PI * (2 * M_PI * o.vel_phase.array()).cos()).matrix();
  o.vel_weight = Eigen::VectorXd::Ones(30);
  const GpmpDof d({std::log(0.25), std::log(1.0), std::log(1e-4), std::log(1e-3)}, 0.0, o);
  for (double s : {0.1, 0.4, 0.7, 0.9}) EXPECT_NEAR(d.predict(s).pos, std::sin(2 * M_PI * s), 5e-3);
}

TEST(Gpmp, VelocityObservationsLowerHeldOutPositionError) {
  // Positions seen at 5 phases only, velocities at 25: with the velocities the error between
  // the position samples drops.
  GpmpObservations pos_only;
  pos_only.pos_phase = Eigen::VectorXd::LinSpaced(5, 0.0, 1.0);
  pos_only.pos_value = (2 * M_PI * pos_only.pos_phase.array()).sin().matrix();
  pos_only.pos_weight = Eigen::VectorXd::Ones(5);
  GpmpObservations both = pos_only;
  both.vel_phase = Eigen::VectorXd::LinSpaced(25, 0.0, 1.0);
  both.vel_value = (2 * M_PI * (2 * M_PI * both.vel_phase.array()).cos()).matrix();
  both.vel_weight = Eigen::VectorXd::Ones(25);
  const GpmpHyper h{std::log(0.2), std::log(1.0), std::log(1e-3), std::log(1e-2)};
  const GpmpDof a(h, 0.0, pos_only), b(h, 0.0, both);
  double ea = 0, eb = 0;
  for (int k = 0; k < 100; ++k) {
    const double s = (k + 0.5) / 100.0, y = std::sin(2 * M_PI * s);
    ea += std::pow(a.predict(s).pos - y, 2);
    eb += std::pow(b.predict(s).pos - y, 2);
  }
  std::printf("held-out position RMSE: positions only %.4f, with velocities %.4f\n",
              std::sqrt(ea / 100), std::sqrt(eb / 100));
  EXPECT_LT(eb, 0.1 * ea);
}

TEST(Gpmp, RejectsBadInput) {
  EXPECT_THROW(MovementPrimitive::fit({}), tandem::Error);
  Demonstration d = sine_demo(10, true);
  Demonstration e = d;
  e.dofs = {"other"};
  EXPECT_THROW(MovementPrimitive::fit({d, e}), tandem::Error);
  e = d;
  e.position(3, 0) = std::nan("");
  EXPECT_THROW(MovementPrimitive::fit({d, e}), tandem::Error);
  GpmpOptions bad;
  bad.grid = 2;
  EXPECT_THROW(MovementPrimitive::fit({d}, bad), tandem::Error);
  const MovementPrimitive mp = MovementPrimitive::fit({d});
  EXPECT_THROW(mp.retrieve(1), tandem::Error);
  EXPECT_THROW(mp.condition_on(e), tandem::Error);
}

// Real pen trajectories (UCI Character Trajectories, shipped in data/): for each of the 20
// letters, train on samples 1–4 and predict sample 5. The 95 % band of a new demonstration must
// cover >= 90 % of the held-out positions (pooled over the letters; per letter printed); the
// RMSE with and without velocity observations is printed (docs/gpmp.md). The sanitizer build's
// small workload (test_util.hpp) takes every second letter and fits with velocities only (the
// fit without them is only printed), the same bounds scaled to 10 letters.
TEST(GpmpRealData, HeldOutLetterInsideBand) {
  const std::string dir = tandem::test::data_dir() + "/uci_chartraj/dtwclust_5_per_letter/";
  CsvSchema s;
  s.position_columns = {"x", "y"};
  s.velocity_columns = {"vx", "vy"};
  s.time_column = "t_s";
  s.velocity_scale = 200.0;  // per-sample velocities at 200 Hz → per second
  int inside_all = 0, n_all = 0, letters_at_90 = 0;
  double sum_rmse[2] = {0, 0};
  const char* letters[] = {"a", "b", "c", "d", "e", "g", "h", "l", "m", "n",
                           "o", "p", "q", "r", "s", "u", "v", "w", "y", "z"};
  const int stride = tandem::test::kSmallWorkload ? 2 : 1;
  int n_letters = 0;
  for (int li = 0; li < 20; li += stride) {
    const char* letter = letters[li];
    ++n_letters;
    std::vector<std::string> train;
    for (int r = 1; r <= 4; ++r) train.push_back(dir + letter + "_0" + std::to_string(r) + ".csv");
    const auto demos = load_demonstrations(train, s);
    const Demonstration test = load_demonstration_csv(dir + letter + "_05.csv", s);
    double rmse[2] = {0, 0}, cover = 0;
    for (int with_vel = 1; with_vel >= (tandem::test::kSmallWorkload ? 1 : 0); --with_vel) {
      GpmpOptions opt;
      opt.use_velocity = with_vel;
      const MovementPrimitive mp = MovementPrimitive::fit(demos, opt);
      double se = 0;
      int inside = 0, n = 0;
      for (int k = 0; k < test.samples(); ++k) {
        const double ph = test.time(k) / test.duration();
        for (int c = 0; c < 2; ++c) {
          const double err = test.position(k, c) - mp.dof(c).predict(ph).pos;
          se += err * err;
          inside += std::abs(err) <= mp.band_half_width(c, ph);
          ++n;
        }
      }
      rmse[with_vel] = std::sqrt(se / n);
      sum_rmse[with_vel] += rmse[with_vel];
      if (with_vel) {
        cover = double(inside) / n;
        inside_all += inside;
        n_all += n;
        letters_at_90 += cover >= 0.9;
      }
    }
    std::printf("letter %s: RMSE with velocities %.4f, without %.4f, band coverage %.3f\n", letter,
                rmse[1], rmse[0], cover);
  }
  const double pooled = double(inside_all) / n_all;
  std::printf("%d letters: mean RMSE with velocities %.4f, without %.4f; pooled coverage %.3f; "
              "%d of %d letters at >= 0.90\n",
              n_letters, sum_rmse[1] / n_letters, sum_rmse[0] / n_letters, pooled, letters_at_90, n_letters);
  EXPECT_GE(pooled, 0.90);
  // 14 of 20 at the time of writing (docs/gpmp.md); at least 13 of 20, 7 of the small workload's 10.
  EXPECT_GE(20 * letters_at_90, 13 * n_letters);
}
