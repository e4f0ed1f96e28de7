// Property test of the filter core over 10⁴ random models and inputs (issue 3): whatever the
// hyper-parameters (length-scales over 2.5 decades around the data's spread, signal amplitudes
// over 3, signal-to-noise ratios up to 2·10³), the
// training-set geometry and the belief, every successful moment-matching call and filter step
// returns finite numbers and symmetric PSD covariances (the innovation covariance PD), a failing
// one leaves the belief untouched, and a belief far from every training input raises the
// out-of-support flag.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <memory>
#include <random>

#include "tandem/filter/gp_adf.hpp"
#include "tandem/filter/moment_matching.hpp"
#include "tandem/gp/se_ard_kernel.hpp"
#include "test_util.hpp"

using namespace tandem::filter;
using tandem::gp::GpHyper;
using tandem::gp::GpModel;

namespace {

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

int uniform_int(std::mt19937_64& rng, int lo, int hi) {
  return std::uniform_int_distribution<int>(lo, hi)(rng);
}

// A GP with random size, random inputs (spread `spread`) and random hyper-parameters drawn
// log-uniformly, whose targets are a draw from that GP's own prior (plus its noise): the
// well-specified models that training by marginal likelihood produces. Length-scales within a
// factor 20 of the inputs' spread, signal amplitudes over 3 decades, signal-to-noise ratios from
// 3 to 2·10³ (twice the soft curb of training, §11.1). Shared length-scales in a third of them.
std::shared_ptr<const GpModel> random_gp(int D, int E, double spread, std::mt19937_64& rng) {
  const int N = uniform_int(rng, 3, 24);
  Eigen::MatrixXd X = spread * tandem::test::randn(N, D, rng);
  GpHyper h;
  h.log_ell.resize(E, D);
  h.log_sf.resize(E);
  h.log_sn.resize(E);
  const bool shared = uniform(rng, 0.0, 1.0) < 0.33;
  Eigen::VectorXd m0 = 0.3 * tandem::test::randn(E, 1, rng);
  Eigen::MatrixXd Y(N, E);
  for (int a = 0; a < E; ++a) {
    for (int d = 0; d < D; ++d)
      h.log_ell(a, d) = shared && a > 0 ? h.log_ell(0, d)
                                        : uniform(rng, std::log(0.05 * spread), std::log(20.0 * spread));
    h.log_sf(a) = uniform(rng, std::log(0.01), std::log(10.0));
    h.log_sn(a) = uniform(rng, h.log_sf(a) - std::log(2e3), h.log_sf(a) - std::log(3.0));
    const Eigen::VectorXd il2 = (-2.0 * h.log_ell.row(a).transpose()).array().exp();
    Eigen::MatrixXd K(N, N);
    for (int i = 0; i < N; ++i)
      for (int j = 0; j < N; ++j)
        K(i, j) = tandem::gp::se_ard(X.row(i).transpose(), X.row(j).transpose(), il2,
                                     std::exp(2.0 * h.log_sf(a)));
    K.diagonal().array() += std::exp(2.0 * h.log_sn(a));
    const Eigen::LLT<Eigen::MatrixXd> L(K);
    Y.col(a) = L.matrixL() * tandem::test::randn(N, 1, rng);
    Y.col(a).array() += m0(a);
  }
  return std::make_shared<const GpModel>(std::move(X), std::move(Y), std::move(h), std::move(m0));
}

// Random covariance with eigenvalues spread over [lo², hi²] and random orientation.
Eigen::MatrixXd random_cov(int D, double lo, double hi, std::mt19937_64& rng) {
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(tandem::test::randn(D, D, rng));
  const Eigen::MatrixXd U = qr.householderQ();
  Eigen::VectorXd ev(D);
  for (int i = 0; i < D; ++i) ev(i) = std::exp(2.0 * uniform(rng, std::log(lo), std::log(hi)));
  Eigen::MatrixXd S = U * ev.asDiagonal() * U.transpose();
  return 0.5 * (S + S.transpose());
}

// S with rows and columns divided by the scales s: S_ij / (s_i s_j).
Eigen::MatrixXd scaled(const Eigen::MatrixXd& S, const Eigen::VectorXd& s) {
  const Eigen::VectorXd inv = s.cwiseInverse();
  return inv.asDiagonal() * S * inv.asDiagonal();
}

// Most negative eigenvalue relative to the matrix's scale, over every check made.
double g_worst_relative_eigenvalue = 0.0;

// Symmetric to rounding and PSD to `tol` of its largest entry (inside the envelope of trained
// models the moments come out PSD to about 1e-9 of their natural scale; 1e-7 leaves a margin and
// still catches any wrong term).
// With `unit_scale`, S has been scaled so that 1 is its natural size and `tol` is absolute.
::testing::AssertionResult sym_psd(const Eigen::MatrixXd& S, bool strictly_pd = false, double tol = 1e-7,
                                   bool unit_scale = false) {
  if (!S.allFinite()) return ::testing::AssertionFailure() << "non-finite entries";
  const double scale = unit_scale ? 1.0 : std::max(S.cwiseAbs().maxCoeff(), 1e-300);
  const double asym = (S - S.transpose()).cwiseAbs().maxCoeff();
  if (asym > 1e-12 * scale) return ::testing::AssertionFailure() << "asymmetry " << asym;
  const double lmin = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(S, Eigen::EigenvaluesOnly)
                          .eigenvalues()
                          .minCoeff();
  g_worst_relative_eigenvalue = std::min(g_worst_relative_eigenvalue, lmin / scale);
  if (lmin < -tol * scale) return ::testing::AssertionFailure() << "eigenvalue " << lmin << " at scale " << scale;
  if (strictly_pd && !(lmin > 0.0)) return ::testing::AssertionFailure() << "not PD: " << lmin;
  return ::testing::AssertionSuccess();
}

}  // namespace

TEST(FilterProperties, TenThousandRandomModelsGiveFiniteSymmetricPsdResults) {
  std::mt19937_64 rng(20261213);
  const int kCases = tandem::test::kSmallWorkload ? 2000 : 10000;  // 2000 under the sanitizers
  int steps_ok = 0, moments_ok = 0, far_cases = 0, far_flagged = 0;
  for (int c = 0; c < kCases; ++c) {
    const int D = uniform_int(rng, 1, 7);
    const int F = uniform_int(rng, 1, 4);
    const double spread = uniform(rng, 0.1, 3.0);
    const auto f = random_gp(D, D, spread, rng);
    const auto h = random_gp(D, F, spread, rng);
    const GpAdfModel model(f, h, uniform(rng, 0.0, 1.0) < 0.8 ? Targets::delta : Targets::absolute);
    GpAdfWorkspace ws(model);
    MomentWorkspace mw(*h);

    // A belief near the data (most cases) or far outside it (every 10th case).
    const bool far = c % 10 == 0;
    Eigen::VectorXd m = spread * tandem::test::randn(D, 1, rng);
    if (far) m.array() += 1e3 * (spread + 20.0);
    Eigen::MatrixXd P = random_cov(D, far ? 1e-3 : 1e-4, far ? 1e-2 : 2.0, rng);
    const Eigen::VectorXd pi = tandem::test::randn(F, 1, rng);
    const Eigen::MatrixXd Spi = c % 7 == 0 ? Eigen::MatrixXd::Zero(F, F) : random_cov(F, 1e-3, 0.5, rng);

    // Moments of h at the belief, with and without output noise.
    for (const bool noise : {true, false}) {
      Eigen::VectorXd M(F);
      Eigen::MatrixXd V(F, F), C(D, F);
      const MomentStatus st = moments(*h, mw, m, P, noise, M, V, C);
      ASSERT_TRUE(st.ok()) << "case " << c;
      ++moments_ok;
      ASSERT_TRUE(M.allFinite() && C.allFinite()) << "case " << c;
      // Rounding in V is relative to each output's prior variance α_a² (the size of the terms
      // moment matching sums), so V is checked after scaling by those.
      Eigen::VectorXd sc(F);
      for (int a = 0; a < F; ++a) sc(a) = std::exp(h->hyper().log_sf(a));
      ASSERT_TRUE(sym_psd(scaled(V, sc), false, 1e-7, true)) << "case " << c << " V\n" << V;
      // The joint covariance of (x, h(x)) is PSD too (Cauchy–Schwarz between P, C and V).
      Eigen::MatrixXd J(D + F, D + F);
      J << P, C, C.transpose(), V;
      Eigen::VectorXd sj(D + F);
      sj << P.diagonal().cwiseSqrt(), sc;
      // P may be nearly singular (condition number up to 4·10⁸ here), and C's rounding is then
      // amplified in the Schur complement V − CᵀP⁻¹C: a looser 1e-6 on the scaled joint.
      ASSERT_TRUE(sym_psd(scaled(0.5 * (J + J.transpose()), sj), false, 1e-6, true)) << "case " << c << " joint\n" << J;
      if (far) {
        EXPECT_EQ(st.out_of_support, F) << "case " << c;
      }
    }

    // One filter step.
    const Eigen::VectorXd m_before = m;
    const Eigen::MatrixXd P_before = P;
    const StepResult r = step(model, ws, m, P, pi, Spi);
    if (r.ok()) {
      ++steps_ok;
      ASSERT_TRUE(m.allFinite()) << "case " << c;
      ASSERT_TRUE(std::isfinite(r.log_likelihood)) << "case " << c;
      ASSERT_TRUE(sym_psd(P)) << "case " << c << " P_k";
      ASSERT_TRUE(sym_psd(ws.Pp)) << "case " << c << " P_p";
      ASSERT_TRUE(sym_psd(ws.S, true)) << "case " << c << " S";
    } else {
      // A failure is a status, and the belief is kept bit for bit.
      ASSERT_TRUE((m.array() == m_before.array()).all()) << "case " << c;
      ASSERT_TRUE((P.array() == P_before.array()).all()) << "case " << c;
    }
    if (far) {
      ++far_cases;
      if (r.out_of_support) ++far_flagged;
    }
  }
  std::printf("filter properties: %d cases, %d steps ok, %d moment calls ok, far cases flagged %d/%d, "
              "worst relative eigenvalue %.2e\n",
              kCases, steps_ok, moments_ok, far_flagged, far_cases, g_worst_relative_eigenvalue);
  // Random models do not make the step fail: a failing case is the exception, not the rule.
  EXPECT_GE(steps_ok, kCases * 99 / 100);
  EXPECT_EQ(far_flagged, far_cases);
}

TEST(FilterProperties, NearTheDataTheFlagStaysDown) {
  // The flag must not be raised at a belief on top of the training inputs with length-scales of
  // the data's size, or it would mean nothing.
  std::mt19937_64 rng(7);
  int flagged = 0;
  for (int c = 0; c < 200; ++c) {
    const int D = uniform_int(rng, 1, 7);
    Eigen::MatrixXd X = tandem::test::randn(20, D, rng);
    Eigen::MatrixXd Y = X.rowwise().sum().array().sin().matrix();
    GpHyper hy;
    hy.log_ell = Eigen::MatrixXd::Constant(1, D, std::log(1.0 + std::sqrt(double(D))));
    hy.log_sf = Eigen::VectorXd::Constant(1, 0.0);
    hy.log_sn = Eigen::VectorXd::Constant(1, std::log(0.05));
    const GpModel g(X, Y, hy, Eigen::VectorXd::Zero(1));
    MomentWorkspace mw(g);
    Eigen::VectorXd M(1);
    Eigen::MatrixXd V(1, 1), C(D, 1);
    const Eigen::VectorXd mu = X.row(c % 20).transpose();
    const MomentStatus st = moments(g, mw, mu, random_cov(D, 1e-3, 0.3, rng), true, M, V, C);
    ASSERT_TRUE(st.ok());
    flagged += st.out_of_support;
  }
  EXPECT_EQ(flagged, 0);
}
