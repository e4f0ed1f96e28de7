// Exact moment matching (MM1)–(MM6) against independent references (math-spec §13): Monte Carlo
// (Rao-Blackwellised, 10⁶ samples, 5 standard errors), tensor Gauss–Hermite quadrature (D ≤ 2),
// the deterministic limit Σ = 0 (GpModel::predict), centred targets, structure, support flag and
// the shared-length-scale path.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "filter/gp_reference.hpp"
#include "tandem/core/error.hpp"
#include "tandem/filter/moment_matching.hpp"

using tandem::filter::MomentCode;
using tandem::filter::moments;
using tandem::filter::MomentStatus;
using tandem::filter::MomentWorkspace;
using tandem::gp::GpModel;

namespace {

struct Mom {
  Eigen::VectorXd M;
  Eigen::MatrixXd V, C;
  MomentStatus st;
};

Mom run(const GpModel& g, const Eigen::VectorXd& mu, const Eigen::MatrixXd& S, bool noise,
        bool shared_geometry = true) {
  MomentWorkspace ws(g);
  ws.use_shared_geometry = shared_geometry;
  Mom r{Eigen::VectorXd(g.e()), Eigen::MatrixXd(g.e(), g.e()), Eigen::MatrixXd(g.d(), g.e()), {}};
  r.st = moments(g, ws, mu, S, noise, r.M, r.V, r.C);
  return r;
}

void expect_within_se(const Eigen::MatrixXd& got, const Eigen::MatrixXd& ref, const Eigen::MatrixXd& se,
                      const char* what) {
  for (Eigen::Index j = 0; j < got.cols(); ++j)
    for (Eigen::Index i = 0; i < got.rows(); ++i) {
      EXPECT_GT(se(i, j), 0.0) << what;
      EXPECT_LE(std::abs(got(i, j) - ref(i, j)), 5.0 * se(i, j))
          << what << "(" << i << "," << j << "): analytic " << got(i, j) << " MC " << ref(i, j)
          << " se " << se(i, j);
    }
}

// |got − ref| ≤ rel·max|ref| + floor, entry by entry.
void expect_near_rel(const Eigen::MatrixXd& got, const Eigen::MatrixXd& ref, double rel, const char* what,
                     double floor = 0.0) {
  const double scale = ref.cwiseAbs().maxCoeff();
  for (Eigen::Index j = 0; j < got.cols(); ++j)
    for (Eigen::Index i = 0; i < got.rows(); ++i)
      EXPECT_LE(std::abs(got(i, j) - ref(i, j)), rel * scale + floor)
          << what << "(" << i << "," << j << "): " << got(i, j) << " vs " << ref(i, j);
}

// Rounding scale of the mean: max_a α_a² Σ_i |β_{a,i}| (the size of the terms summed in (MM2)).
// V = βᵀQβ − M² cancels terms of size κ² (§11.6), so its rounding floor is ~ε·κ².
double kappa(const GpModel& g) {
  double k = 0.0;
  for (int a = 0; a < g.e(); ++a) k = std::max(k, g.signal_var(a) * g.beta().col(a).cwiseAbs().sum());
  return k;
}
constexpr double kEps = 2.220446049250313e-16;

}  // namespace

// §13.1: every entry of M, V and C within 5 batch-means standard errors of a Rao-Blackwellised
// Monte Carlo estimate (100 batches × 10⁴ samples; × 10³ in the sanitizer build's small
// workload, test_util.hpp), D ∈ {1, 3, 7}, E ∈ {1, 3}, non-diagonal Σ.
class MomentsVsMonteCarlo : public ::testing::TestWithParam<std::tuple<int, int>> {};

TEST_P(MomentsVsMonteCarlo, EveryEntryWithinFiveStandardErrors) {
  const auto [D, E] = GetParam();
  const int N = 15 + 2 * D;
  const std::uint64_t seed = 100 + 10 * D + E;
  const GpModel g = tandem::test::make_gp(N, D, E, seed);
  std::mt19937_64 rng(seed + 1);
  const Eigen::VectorXd mu = 0.4 * tandem::test::randn(D, 1, rng);
  const Eigen::MatrixXd S = tandem::test::random_cov(D, 0.6, rng);
  const bool noise = (D + E) % 4 == 0;  // half of the cases with σ_n², half latent
  const Mom m = run(g, mu, S, noise);
  ASSERT_TRUE(m.st.ok());
  EXPECT_EQ(m.st.out_of_support, 0);
  const auto mc = tandem::test::mc_moments(g, mu, S, noise, 100, tandem::test::kMcPerBatch, seed + 2);
  expect_within_se(m.M, mc.M, mc.se_M, "M");
  expect_within_se(m.V, mc.V, mc.se_V, "V");
  expect_within_se(m.C, mc.C, mc.se_C, "C");
  // The comparison is informative: the standard errors are small against the moments (bounds
  // for 10⁶ samples, scaled to the sample count).
  EXPECT_LT(mc.se_V.maxCoeff(), 0.02 * tandem::test::kMcSeScale * m.V.diagonal().maxCoeff());
  EXPECT_GT(m.C.cwiseAbs().maxCoeff(), 20.0 / tandem::test::kMcSeScale * mc.se_C.maxCoeff());
}

INSTANTIATE_TEST_SUITE_P(Dims, MomentsVsMonteCarlo,
                         ::testing::Combine(::testing::Values(1, 3, 7), ::testing::Values(1, 3)));

// The FITC posterior (gp_model.hpp) through the same moment matching: every entry within 5
// standard errors of Monte Carlo over the reference's N-dimensional dense FITC formulas (not the
// model's β and R), pseudo-inputs off the data; the shared-geometry path gives the same moments.
TEST(MomentsVsMonteCarlo, FitcPosteriorWithinFiveStandardErrors) {
  for (const auto& [D, shared] : {std::pair{3, false}, std::pair{7, true}}) {
    const int E = 3, M = 10 + D, N = 60;
    const std::uint64_t seed = 700 + D;
    const GpModel g = tandem::test::make_fitc_gp(M, N, D, E, seed, shared);
    ASSERT_EQ(g.shared_length_scales(), shared);
    std::mt19937_64 rng(seed + 1);
    const Eigen::VectorXd mu = 0.4 * tandem::test::randn(D, 1, rng);
    const Eigen::MatrixXd S = tandem::test::random_cov(D, 0.6, rng);
    const Mom m = run(g, mu, S, D == 3);
    ASSERT_TRUE(m.st.ok());
    const auto mc = tandem::test::mc_moments(
        g, mu, S, D == 3, 100, tandem::test::kMcPerBatch, seed + 2,
        [](const Eigen::VectorXd&, const Eigen::MatrixXd&, const Eigen::MatrixXd&) {},
        [](const GpModel& model, const Eigen::MatrixXd& Xs, Eigen::MatrixXd& mean, Eigen::MatrixXd& var) {
          tandem::test::fitc_dense_points(model, Xs, mean, var);
        });
    expect_within_se(m.M, mc.M, mc.se_M, "FITC M");
    expect_within_se(m.V, mc.V, mc.se_V, "FITC V");
    expect_within_se(m.C, mc.C, mc.se_C, "FITC C");
    EXPECT_LT(mc.se_V.maxCoeff(), 0.02 * tandem::test::kMcSeScale * m.V.diagonal().maxCoeff());
    EXPECT_GT(m.C.cwiseAbs().maxCoeff(), 20.0 / tandem::test::kMcSeScale * mc.se_C.maxCoeff());
    if (shared) {
      const Mom general = run(g, mu, S, false, false), fast = run(g, mu, S, false, true);
      expect_near_rel(fast.M, general.M, 1e-12, "shared M");
      expect_near_rel(fast.V, general.V, 1e-12, "shared V");
      expect_near_rel(fast.C, general.C, 1e-12, "shared C");
    }
  }
}

// §13.2: tensor Gauss–Hermite quadrature on x = μ + L z, 60 and 80 nodes per dimension.
namespace {
Mom gauss_hermite_moments(const GpModel& g, const Eigen::VectorXd& mu, const Eigen::MatrixXd& S,
                          bool noise, int n) {
  const int D = g.d(), E = g.e();
  Eigen::VectorXd z, w;
  tandem::test::gauss_hermite(n, z, w);
  const Eigen::MatrixXd L = S.llt().matrixL();
  const int P = D == 1 ? n : n * n;
  Eigen::MatrixXd Z(D, P);
  Eigen::VectorXd W(P);
  for (int k = 0; k < P; ++k) {
    Z(0, k) = z(k % n);
    W(k) = w(k % n);
    if (D == 2) {
      Z(1, k) = z(k / n);
      W(k) *= w(k / n);
    }
  }
  const Eigen::MatrixXd dx = L * Z;
  const Eigen::MatrixXd Xs = dx.colwise() + mu;
  Eigen::MatrixXd mean, var;
  tandem::test::eval_points(g, Xs, mean, var);
  Mom r;
  r.M = mean * W;
  const Eigen::MatrixXd mc = mean.colwise() - r.M;
  r.V = mc * W.asDiagonal() * mc.transpose();
  r.V.diagonal() += var * W;
  if (noise)
    for (int a = 0; a < E; ++a) r.V(a, a) += g.noise_var(a);
  r.C = dx * W.asDiagonal() * mc.transpose();
  return r;
}
}  // namespace

TEST(MomentsVsQuadrature, OneAndTwoDimensionalInputsAgreeTo1e9) {
  for (int D = 1; D <= 2; ++D) {
    for (int E : {1, 3}) {
      const GpModel g = tandem::test::make_gp(20, D, E, 300 + 10 * D + E);
      std::mt19937_64 rng(7 + D);
      const Eigen::VectorXd mu = 0.3 * tandem::test::randn(D, 1, rng);
      const Eigen::MatrixXd S = tandem::test::random_cov(D, 0.5, rng);
      const Mom m = run(g, mu, S, true);
      ASSERT_TRUE(m.st.ok());
      const Mom q60 = gauss_hermite_moments(g, mu, S, true, 60);
      const Mom q80 = gauss_hermite_moments(g, mu, S, true, 80);
      // The reference has converged ...
      const double k = kappa(g), fM = 16 * kEps * k, fV = 16 * kEps * k * k;
      expect_near_rel(q60.M, q80.M, 1e-12, "GH M 60 vs 80", fM);
      expect_near_rel(q60.V, q80.V, 1e-12, "GH V 60 vs 80", fV);
      expect_near_rel(q60.C, q80.C, 1e-12, "GH C 60 vs 80", fM);
      // ... and the analytic moments reproduce it.
      expect_near_rel(m.M, q80.M, 1e-9, "M");
      expect_near_rel(m.V, q80.V, 1e-9, "V");
      expect_near_rel(m.C, q80.C, 1e-9, "C");
    }
  }
}

// §13.8: Σ = 0 gives the deterministic prediction; Σ = 1e-12 I differs only by ~1e-12.
TEST(Moments, ZeroCovarianceGivesPrediction) {
  const int D = 3, E = 3;
  const GpModel g = tandem::test::make_gp(25, D, E, 41);
  const Eigen::VectorXd mu = Eigen::Vector3d(0.2, -0.4, 0.1);
  Eigen::VectorXd pm(E), pv(E);
  g.predict(mu, pm, pv);
  for (bool shared_geometry : {true, false}) {
    const Mom m0 = run(g, mu, Eigen::MatrixXd::Zero(D, D), true, shared_geometry);
    ASSERT_TRUE(m0.st.ok());
    Eigen::MatrixXd Vref = Eigen::MatrixXd::Zero(E, E);
    for (int a = 0; a < E; ++a) Vref(a, a) = pv(a) + g.noise_var(a);
    const double k = kappa(g);
    EXPECT_LE((m0.M - pm).cwiseAbs().maxCoeff(), 8 * kEps * k);
    EXPECT_LE((m0.V - Vref).cwiseAbs().maxCoeff(), 8 * kEps * k * k);
    EXPECT_EQ(m0.C.cwiseAbs().maxCoeff(), 0.0);

    const Mom m1 = run(g, mu, 1e-12 * Eigen::MatrixXd::Identity(D, D), true, shared_geometry);
    ASSERT_TRUE(m1.st.ok());
    ASSERT_TRUE(m1.M.allFinite() && m1.V.allFinite() && m1.C.allFinite());
    EXPECT_LE((m1.M - pm).cwiseAbs().maxCoeff(), 1e-11);
    EXPECT_LE((m1.V - Vref).cwiseAbs().maxCoeff(), 1e-11 + 8 * kEps * k * k);
    EXPECT_LE(m1.C.cwiseAbs().maxCoeff(), 1e-11);
    EXPECT_GT(m1.C.cwiseAbs().maxCoeff(), 0.0);
  }
}

// §13.9: adding a constant to Y and to m0 shifts only M.
TEST(Moments, CentredAndUncentredTargetsDifferOnlyInTheMean) {
  const int D = 3, E = 3;
  const double c = 7.5;
  const GpModel g0 = tandem::test::make_gp(20, D, E, 52);
  const GpModel g1 = tandem::test::make_gp(20, D, E, 52, false, c);
  std::mt19937_64 rng(5);
  const Eigen::VectorXd mu = 0.3 * tandem::test::randn(D, 1, rng);
  const Eigen::MatrixXd S = tandem::test::random_cov(D, 0.5, rng);
  const Mom a = run(g0, mu, S, true), b = run(g1, mu, S, true);
  const double k = kappa(g0);
  EXPECT_LE((b.M - a.M - Eigen::VectorXd::Constant(E, c)).cwiseAbs().maxCoeff(), 8 * kEps * (k + c));
  EXPECT_LE((b.V - a.V).cwiseAbs().maxCoeff(), 8 * kEps * k * k);
  EXPECT_LE((b.C - a.C).cwiseAbs().maxCoeff(), 8 * kEps * k);
}

// §13.10: V exactly symmetric and PSD, with and without noise; with noise V ≥ diag σ_n² adds.
TEST(Moments, CovarianceIsSymmetricPositiveSemidefinite) {
  for (int D : {2, 7}) {
    const GpModel g = tandem::test::make_gp(30, D, 3, 60 + D);
    std::mt19937_64 rng(61 + D);
    for (int rep = 0; rep < 5; ++rep) {
      const Eigen::VectorXd mu = tandem::test::randn(D, 1, rng);
      const Eigen::MatrixXd S = tandem::test::random_cov(D, 0.3 + 0.4 * rep, rng);
      const Mom lat = run(g, mu, S, false), noisy = run(g, mu, S, true);
      ASSERT_TRUE(lat.st.ok() && noisy.st.ok());
      EXPECT_EQ(lat.V, lat.V.transpose());
      EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(lat.V).eigenvalues().minCoeff(), -1e-14);
      Eigen::MatrixXd dV = noisy.V - lat.V;
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(dV(a, a), g.noise_var(a), 1e-15);
      dV.diagonal().setZero();
      EXPECT_EQ(dV.cwiseAbs().maxCoeff(), 0.0);
      EXPECT_EQ(lat.M, noisy.M);
    }
  }
}

// §11.4: far from the data the output is flagged and the moments revert to the prior.
TEST(Moments, OutOfSupportIsFlaggedAndRevertsToThePrior) {
  const int D = 3, E = 3;
  const GpModel g = tandem::test::make_gp(20, D, E, 70);
  const Eigen::MatrixXd S = 0.1 * Eigen::MatrixXd::Identity(D, D);
  const Mom near = run(g, Eigen::VectorXd::Zero(D), S, true);
  EXPECT_EQ(near.st.out_of_support, 0);
  const Mom far = run(g, Eigen::VectorXd::Constant(D, 40.0), S, true);
  ASSERT_TRUE(far.st.ok());
  EXPECT_EQ(far.st.out_of_support, E);
  EXPECT_TRUE(far.st.any_out_of_support());
  for (int a = 0; a < E; ++a) {
    EXPECT_NEAR(far.M(a), g.mean()(a), 1e-12);
    EXPECT_NEAR(far.V(a, a), g.signal_var(a) + g.noise_var(a), 1e-12);
  }
  EXPECT_LE(far.C.cwiseAbs().maxCoeff(), 1e-12);
}

// The shared-length-scale path builds Q̂ once; it must equal the general per-pair path.
TEST(Moments, SharedLengthScalePathEqualsGeneralPath) {
  for (int D : {1, 4}) {
    const GpModel g = tandem::test::make_gp(25, D, 3, 80 + D, /*shared=*/true);
    ASSERT_TRUE(g.shared_length_scales());
    std::mt19937_64 rng(81);
    const Eigen::VectorXd mu = 0.5 * tandem::test::randn(D, 1, rng);
    const Eigen::MatrixXd S = tandem::test::random_cov(D, 0.7, rng);
    const Mom fast = run(g, mu, S, true, true), gen = run(g, mu, S, true, false);
    const double k = kappa(g);
    expect_near_rel(fast.M, gen.M, 0.0, "M", 8 * kEps * k);
    expect_near_rel(fast.V, gen.V, 0.0, "V", 8 * kEps * k * k);
    expect_near_rel(fast.C, gen.C, 0.0, "C", 8 * kEps * k);
  }
}

TEST(Moments, BadInputsAreReportedOrRejected) {
  const GpModel g = tandem::test::make_gp(10, 2, 2, 90);
  MomentWorkspace ws(g);
  Eigen::VectorXd M(2);
  Eigen::MatrixXd V(2, 2), C(2, 2);
  Eigen::Vector2d mu(0.0, 0.0);
  Eigen::Matrix2d S = Eigen::Matrix2d::Identity();
  M.setConstant(-1.0);
  Eigen::Vector2d bad(std::nan(""), 0.0);
  EXPECT_EQ(moments(g, ws, bad, S, true, M, V, C).code, MomentCode::non_finite_input);
  EXPECT_EQ(M(0), -1.0);  // untouched
  EXPECT_EQ(moments(g, ws, mu, -100.0 * S, true, M, V, C).code, MomentCode::input_not_psd);
  EXPECT_EQ(M(0), -1.0);
  EXPECT_THROW(moments(g, ws, Eigen::Vector3d::Zero(), S, true, M, V, C), tandem::Error);
  const GpModel other = tandem::test::make_gp(11, 2, 2, 91);
  EXPECT_THROW(moments(other, ws, mu, S, true, M, V, C), tandem::Error);
}
