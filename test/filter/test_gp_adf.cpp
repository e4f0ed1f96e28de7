// GP-ADF step (math-spec §6) against independent references: the predict moments (P1)/(P2) by
// Rao-Blackwellised Monte Carlo through f's posterior, the update (U1)–(U5) as Gaussian
// conditioning on the Monte-Carlo-estimated joint of (ξ_k, π_k), and the conditioning formula
// with explicit inverses on the analytic joint. Plus failure statuses and the look-ahead.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <memory>

#include "filter/gp_reference.hpp"
#include "tandem/core/error.hpp"
#include "tandem/filter/gp_adf.hpp"

using namespace tandem::filter;
using tandem::gp::GpModel;

namespace {

struct Fixture {
  std::shared_ptr<const GpModel> f, h;
  Eigen::VectorXd m, pi;
  Eigen::MatrixXd P, Spi;
};

Fixture make_fixture(int D, int F, std::uint64_t seed) {
  Fixture x;
  // Delta-target dynamics: small increments (targets scaled by make_gp's sin ∈ [−1, 1]).
  x.f = std::make_shared<const GpModel>(tandem::test::make_gp(20, D, D, seed));
  x.h = std::make_shared<const GpModel>(tandem::test::make_gp(25, D, F, seed + 1));
  std::mt19937_64 rng(seed + 2);
  x.m = 0.3 * tandem::test::randn(D, 1, rng);
  x.P = tandem::test::random_cov(D, 0.4, rng);
  x.pi = 0.5 * tandem::test::randn(F, 1, rng);
  x.Spi = tandem::test::random_cov(F, 0.2, rng);
  return x;
}

// Mean and batch-means standard error of a quantity computed once per batch.
struct BatchStat {
  Eigen::MatrixXd sum, sum2;
  int n = 0;
  void add(const Eigen::MatrixXd& v) {
    if (n == 0) {
      sum = Eigen::MatrixXd::Zero(v.rows(), v.cols());
      sum2 = sum;
    }
    sum += v;
    sum2 += v.cwiseAbs2();
    ++n;
  }
  Eigen::MatrixXd se() const {
    const Eigen::ArrayXXd mean = sum.array() / n;
    return ((sum2.array() / n - mean.square()).max(0.0) / (n - 1.0)).sqrt().matrix();
  }
};

// Monte Carlo of ξ_k = A ξ + g(B ξ) + ε with ξ ~ N(m, P), g = f's latent function and ε its
// predictive spread plus noise: the batch means of the mean and the covariance of ξ_k.
void mc_recursion(const GpModel& f, const Eigen::VectorXd& m, const Eigen::MatrixXd& P, const Eigen::MatrixXd& A,
                  const Eigen::MatrixXd& B, int batches, std::uint64_t seed, BatchStat& bm, BatchStat& bP) {
  std::mt19937_64 rng(seed);
  const Eigen::Index D = m.size();
  const Eigen::MatrixXd L = P.llt().matrixL();
  Eigen::MatrixXd mean, var;
  const int per = 10000;
  for (int b = 0; b < batches; ++b) {
    Eigen::MatrixXd X = L * tandem::test::randn(D, per, rng);
    X.colwise() += m;
    tandem::test::eval_points(f, B * X, mean, var);
    Eigen::MatrixXd Xn = A * X;
    const Eigen::MatrixXd eps = tandem::test::randn(D, per, rng);
    for (int k = 0; k < per; ++k)
      for (Eigen::Index i = 0; i < D; ++i) Xn(i, k) += mean(i, k) + std::sqrt(var(i, k) + f.noise_var(i)) * eps(i, k);
    const Eigen::VectorXd mb = Xn.rowwise().mean();
    const Eigen::MatrixXd c = Xn.colwise() - mb;
    bm.add(mb);
    bP.add(c * c.transpose() / (per - 1.0));
  }
}

// predict() with m_p, P_p aliasing m, P gives (bit for bit) the out-of-place result mp, Pp.
void expect_in_place_predict(const GpAdfModel& model, GpAdfWorkspace& ws, const Eigen::VectorXd& m0,
                             const Eigen::MatrixXd& P0, const Eigen::VectorXd& mp, const Eigen::MatrixXd& Pp) {
  Eigen::VectorXd m = m0;
  Eigen::MatrixXd P = P0;
  ASSERT_TRUE(predict(model, ws, m, P, m, P).ok());
  EXPECT_EQ(m, mp);
  EXPECT_EQ(P, Pp);
}

void expect_within(const Eigen::MatrixXd& got, const Eigen::MatrixXd& ref, const Eigen::MatrixXd& se,
                   double k, const char* what) {
  for (Eigen::Index j = 0; j < got.cols(); ++j)
    for (Eigen::Index i = 0; i < got.rows(); ++i)
      EXPECT_LE(std::abs(got(i, j) - ref(i, j)), k * se(i, j))
          << what << "(" << i << "," << j << "): " << got(i, j) << " vs " << ref(i, j) << " se " << se(i, j);
}

}  // namespace

class GpAdfVsMonteCarlo : public ::testing::TestWithParam<Targets> {};

TEST_P(GpAdfVsMonteCarlo, PredictAndUpdateWithinFiveStandardErrors) {
  const int D = 3, F = 2;
  const Fixture x = make_fixture(D, F, GetParam() == Targets::delta ? 500 : 600);
  const GpAdfModel model(x.f, x.h, GetParam());
  GpAdfWorkspace ws(model);

  // Analytic predict and step.
  Eigen::VectorXd mp(D);
  Eigen::MatrixXd Pp(D, D);
  ASSERT_TRUE(predict(model, ws, x.m, x.P, mp, Pp).ok());
  Eigen::VectorXd mk = x.m;
  Eigen::MatrixXd Pk = x.P;
  const StepResult res = step(model, ws, mk, Pk, x.pi, x.Spi);
  ASSERT_TRUE(res.ok());
  EXPECT_EQ(res.jitter, 0.0);
  EXPECT_FALSE(res.out_of_support);

  // Predict by MC through f's posterior (mean + variance + process noise): ξ_k moments.
  const bool delta = GetParam() == Targets::delta;
  auto to_pred = [&](const Eigen::VectorXd& M, const Eigen::MatrixXd& V, const Eigen::MatrixXd& C,
                     Eigen::VectorXd& m_out, Eigen::MatrixXd& P_out) {
    m_out = delta ? Eigen::VectorXd(x.m + M) : M;
    P_out = delta ? Eigen::MatrixXd(x.P + V + C + C.transpose()) : V;
  };
  BatchStat bm, bP;
  const auto mcf = tandem::test::mc_moments(
      *x.f, x.m, x.P, true, 100, tandem::test::kMcPerBatch, 501,
      [&](const Eigen::VectorXd& M, const Eigen::MatrixXd& V, const Eigen::MatrixXd& C) {
        Eigen::VectorXd a;
        Eigen::MatrixXd b;
        to_pred(M, V, C, a, b);
        bm.add(a);
        bP.add(b);
      });
  Eigen::VectorXd mp_mc;
  Eigen::MatrixXd Pp_mc;
  to_pred(mcf.M, mcf.V, mcf.C, mp_mc, Pp_mc);
  expect_within(mp, mp_mc, bm.se(), 5.0, "m_p");
  expect_within(Pp, Pp_mc, bP.se(), 5.0, "P_p");

  // Update: MC joint of (ξ_k, π_k) at the Gaussian N(m_p, P_p), then Gaussian conditioning.
  auto condition = [&](const Eigen::VectorXd& mh, const Eigen::MatrixXd& Sh, const Eigen::MatrixXd& Cxh,
                       Eigen::VectorXd& m_out, Eigen::MatrixXd& P_out, double& ll) {
    const Eigen::MatrixXd S = Sh + x.Spi;
    const Eigen::MatrixXd Si = S.inverse();  // reference only
    const Eigen::VectorXd r = x.pi - mh;
    m_out = mp + Cxh * Si * r;
    P_out = Pp - Cxh * Si * Cxh.transpose();
    ll = -0.5 * r.dot(Si * r) - 0.5 * std::log(S.determinant()) - 0.5 * F * std::log(2 * M_PI);
  };
  BatchStat bmk, bPk, bll;
  const auto mch = tandem::test::mc_moments(
      *x.h, mp, Pp, true, 100, tandem::test::kMcPerBatch, 502,
      [&](const Eigen::VectorXd& M, const Eigen::MatrixXd& V, const Eigen::MatrixXd& C) {
        Eigen::VectorXd a;
        Eigen::MatrixXd b;
        double ll;
        condition(M, V, C, a, b, ll);
        bmk.add(a);
        bPk.add(b);
        bll.add(Eigen::MatrixXd::Constant(1, 1, ll));
      });
  Eigen::VectorXd mk_mc;
  Eigen::MatrixXd Pk_mc;
  double ll_mc;
  condition(mch.M, mch.V, mch.C, mk_mc, Pk_mc, ll_mc);
  expect_within(mk, mk_mc, bmk.se(), 5.0, "m_k");
  expect_within(Pk, Pk_mc, bPk.se(), 5.0, "P_k");
  EXPECT_LE(std::abs(res.log_likelihood - ll_mc), 5.0 * bll.se()(0, 0));
  // The update moved the belief by much more than the MC resolution (20 standard errors of 10⁶
  // samples, scaled to the sample count).
  EXPECT_GT((mk - mp).cwiseAbs().maxCoeff(), 20.0 / tandem::test::kMcSeScale * bmk.se().maxCoeff());
  EXPECT_EQ(Pk, Pk.transpose());
  EXPECT_GT(Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Pk).eigenvalues().minCoeff(), 0.0);
}

INSTANTIATE_TEST_SUITE_P(Targets, GpAdfVsMonteCarlo, ::testing::Values(Targets::delta, Targets::absolute));

// Mixed conventions (a style state: joints absolute, phase and style integrated), against a
// direct Monte Carlo of ξ_k = A ξ_{k−1} + g(ξ_{k−1}): x ~ N(m, P), then each output of g drawn
// from f's predictive N(μ_a(x), σ_a²(x) + σ_n,a²), 10⁶ samples in 100 batches (10⁵ in the
// sanitizer build's small workload).
TEST(GpAdf, MixedTargetsPredictMatchesMonteCarlo) {
  const int D = 3, F = 2;
  const Fixture x = make_fixture(D, F, 700);
  const std::vector<Targets> conv = {Targets::absolute, Targets::delta, Targets::delta};
  const GpAdfModel model(x.f, x.h, conv);
  EXPECT_FALSE(model.all_targets(Targets::delta));
  EXPECT_EQ(model.carry(), Eigen::Vector3d(0, 1, 1));
  GpAdfWorkspace ws(model);
  Eigen::VectorXd mp(D);
  Eigen::MatrixXd Pp(D, D);
  ASSERT_TRUE(predict(model, ws, x.m, x.P, mp, Pp).ok());

  std::mt19937_64 rng(701);
  const Eigen::MatrixXd L = x.P.llt().matrixL();
  const Eigen::Vector3d a(0, 1, 1);
  BatchStat bm, bP;
  Eigen::MatrixXd mean, var;
  const int per = tandem::test::kMcPerBatch;
  for (int b = 0; b < 100; ++b) {
    Eigen::MatrixXd X = L * tandem::test::randn(D, per, rng);
    X.colwise() += x.m;
    tandem::test::eval_points(*x.f, X, mean, var);
    Eigen::MatrixXd Xn(D, per);
    const Eigen::MatrixXd eps = tandem::test::randn(D, per, rng);
    for (int k = 0; k < per; ++k)
      for (int i = 0; i < D; ++i)
        Xn(i, k) = a(i) * X(i, k) + mean(i, k) + std::sqrt(var(i, k) + x.f->noise_var(i)) * eps(i, k);
    const Eigen::VectorXd mb = Xn.rowwise().mean();
    const Eigen::MatrixXd c = Xn.colwise() - mb;
    bm.add(mb);
    bP.add(c * c.transpose() / (per - 1.0));
  }
  expect_within(mp, bm.sum / bm.n, bm.se(), 5.0, "m_p");
  expect_within(Pp, bP.sum / bP.n, bP.se(), 5.0, "P_p");
  // The absolute row is the absolute-target prediction, the delta rows the delta one.
  const GpAdfModel all_abs(x.f, x.h, Targets::absolute), all_delta(x.f, x.h, Targets::delta);
  GpAdfWorkspace wa(all_abs), wd(all_delta);
  Eigen::VectorXd ma(D), md(D);
  Eigen::MatrixXd Pa(D, D), Pd(D, D);
  ASSERT_TRUE(predict(all_abs, wa, x.m, x.P, ma, Pa).ok());
  ASSERT_TRUE(predict(all_delta, wd, x.m, x.P, md, Pd).ok());
  EXPECT_DOUBLE_EQ(mp(0), ma(0));
  EXPECT_DOUBLE_EQ(Pp(0, 0), Pa(0, 0));
  EXPECT_DOUBLE_EQ(mp(2), md(2));
  EXPECT_NEAR(Pp(1, 2), Pd(1, 2), 1e-15);
  EXPECT_THROW(GpAdfModel(x.f, x.h, std::vector<Targets>{Targets::delta}), tandem::Error);
}

// Advance outputs (a phase advancing by its rate, s_k = s_{k−1} + ρ_{k−1} + g_s): against a
// direct Monte Carlo of ξ_k = A ξ_{k−1} + g(ξ_{k−1}) with A's off-diagonal entry (10⁶ samples in
// 100 batches), against the dense formula A P Aᵀ + V + A C + (A C)ᵀ on f's own moments, and
// in place (m_p, P_p aliasing m, P) bit-equal to out of place.
TEST(GpAdf, AdvanceTargetsPredictMatchesMonteCarlo) {
  const int D = 4, F = 2;
  const Fixture x = make_fixture(D, F, 710);
  const std::vector<Targets> conv = {Targets::absolute, Targets::advance, Targets::delta, Targets::delta};
  const GpAdfModel model(x.f, x.h, conv);
  EXPECT_TRUE(model.has_advance());
  EXPECT_EQ(model.carry(), Eigen::Vector4d(0, 1, 1, 1));
  GpAdfWorkspace ws(model);
  Eigen::VectorXd mp(D);
  Eigen::MatrixXd Pp(D, D);
  ASSERT_TRUE(predict(model, ws, x.m, x.P, mp, Pp).ok());
  Eigen::Matrix4d A = Eigen::Vector4d(0, 1, 1, 1).asDiagonal();
  A(1, 2) = 1.0;
  {  // dense reference on the same moments
    const Eigen::MatrixXd AC = A * ws.Cf;
    const Eigen::MatrixXd Pref = A * x.P * A.transpose() + ws.Vf + AC + AC.transpose();
    EXPECT_LT((mp - (A * x.m + ws.Mf)).cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_LT((Pp - 0.5 * (Pref + Pref.transpose())).cwiseAbs().maxCoeff(), 1e-14);
  }
  expect_in_place_predict(model, ws, x.m, x.P, mp, Pp);
  BatchStat bm, bP;
  mc_recursion(*x.f, x.m, x.P, A, Eigen::MatrixXd::Identity(D, D), 100, 711, bm, bP);
  expect_within(mp, bm.sum / bm.n, bm.se(), 5.0, "m_p");
  expect_within(Pp, bP.sum / bP.n, bP.se(), 5.0, "P_p");
  // An advance output needs the rate after it.
  EXPECT_THROW(GpAdfModel(x.f, x.h, std::vector<Targets>{Targets::delta, Targets::delta, Targets::delta, Targets::advance}),
               tandem::Error);
}

// Advanced inputs (GpAdfModel::advanced_inputs): ξ_k = A ξ_{k−1} + g(B ξ_{k−1}), B = I + e_1 e_2ᵀ
// (the phase moved on by its rate before f reads it). Against an independent moment call at
// N(B m, B P Bᵀ) with the dense formula A m + M, A P Aᵀ + V + A₀ C + (A₀ C)ᵀ, and against a
// direct Monte Carlo of the recursion (3·10⁵ samples; 10⁵ in the sanitizer build); in place
// bit-equal to out of place; refused without an advance output.
TEST(GpAdf, AdvancedInputsPredictMatchesMonteCarlo) {
  const int D = 4, F = 2;
  const Fixture x = make_fixture(D, F, 720);
  const std::vector<Targets> conv = {Targets::absolute, Targets::advance, Targets::delta, Targets::delta};
  const GpAdfModel model(x.f, x.h, conv, true);
  EXPECT_TRUE(model.advanced_inputs());
  GpAdfWorkspace ws(model);
  Eigen::VectorXd mp(D);
  Eigen::MatrixXd Pp(D, D);
  ASSERT_TRUE(predict(model, ws, x.m, x.P, mp, Pp).ok());
  Eigen::Matrix4d A0 = Eigen::Vector4d(0, 1, 1, 1).asDiagonal(), B = Eigen::Matrix4d::Identity();
  B(1, 2) = 1.0;
  const Eigen::Matrix4d A = A0 * B;
  {  // dense reference on independently computed moments at the advanced belief
    MomentWorkspace wf(*x.f);
    Eigen::VectorXd M(D);
    Eigen::MatrixXd V(D, D), C(D, D);
    const Eigen::VectorXd mx = B * x.m;
    const Eigen::MatrixXd Px = B * x.P * B.transpose();
    ASSERT_TRUE(moments(*x.f, wf, mx, Px, true, M, V, C).ok());
    const Eigen::MatrixXd AC = A0 * C;
    const Eigen::MatrixXd Pref = A * x.P * A.transpose() + V + AC + AC.transpose();
    EXPECT_LT((mp - (A * x.m + M)).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_LT((Pp - 0.5 * (Pref + Pref.transpose())).cwiseAbs().maxCoeff(), 1e-13);
  }
  expect_in_place_predict(model, ws, x.m, x.P, mp, Pp);
  {  // not the plain advance model's prediction
    const GpAdfModel plain(x.f, x.h, conv);
    GpAdfWorkspace wp(plain);
    Eigen::VectorXd mq(D);
    Eigen::MatrixXd Pq(D, D);
    ASSERT_TRUE(predict(plain, wp, x.m, x.P, mq, Pq).ok());
    EXPECT_GT((mq - mp).cwiseAbs().maxCoeff(), 1e-6);
  }
  BatchStat bm, bP;
  mc_recursion(*x.f, x.m, x.P, A, B, tandem::test::kSmallWorkload ? 10 : 30, 721, bm, bP);
  expect_within(mp, bm.sum / bm.n, bm.se(), 5.0, "m_p");
  expect_within(Pp, bP.sum / bP.n, bP.se(), 5.0, "P_p");
  EXPECT_THROW(GpAdfModel(x.f, x.h, std::vector<Targets>(D, Targets::delta), true), tandem::Error);
}

// (U1)–(U5) and log N(π | m_h, S) equal the dense conditioning formulas on the analytic joint.
TEST(GpAdf, UpdateEqualsDenseConditioning) {
  const int D = 4, F = 3;
  const Fixture x = make_fixture(D, F, 700);
  const GpAdfModel model(x.f, x.h);
  GpAdfWorkspace ws(model);
  Eigen::VectorXd mk = x.m;
  Eigen::MatrixXd Pk = x.P;
  const StepResult res = step(model, ws, mk, Pk, x.pi, x.Spi);
  ASSERT_TRUE(res.ok());
  // Reference joint from an independent moment call at the workspace's predicted belief.
  MomentWorkspace wh(*x.h);
  Eigen::VectorXd mh(F);
  Eigen::MatrixXd Sh(F, F), C(D, F);
  ASSERT_TRUE(moments(*x.h, wh, ws.mp, ws.Pp, true, mh, Sh, C).ok());
  const Eigen::MatrixXd S = Sh + x.Spi, Si = S.inverse();
  const Eigen::VectorXd r = x.pi - mh;
  const Eigen::VectorXd m_ref = ws.mp + C * Si * r;
  const Eigen::MatrixXd P_ref = ws.Pp - C * Si * C.transpose();
  const double ll_ref = -0.5 * r.dot(Si * r) - 0.5 * std::log(S.determinant()) - 0.5 * F * std::log(2 * M_PI);
  EXPECT_LE((mk - m_ref).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LE((Pk - P_ref).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(res.log_likelihood, ll_ref, 1e-10);
}

// update() alone, at any Gaussian N(m_pred, P_pred) (here not made by predict()), against the
// same dense conditioning; its failures keep the outputs; its wrong dimensions throw.
TEST(GpAdf, UpdateAloneEqualsDenseConditioning) {
  const int D = 4, F = 3;
  const Fixture x = make_fixture(D, F, 705);
  const GpAdfModel model(x.f, x.h);
  GpAdfWorkspace ws(model);
  Eigen::VectorXd mk = Eigen::VectorXd::Constant(D, 9.0);
  Eigen::MatrixXd Pk = Eigen::MatrixXd::Constant(D, D, 9.0);
  const StepResult res = update(model, ws, x.m, x.P, x.pi, x.Spi, mk, Pk);
  ASSERT_TRUE(res.ok());
  EXPECT_TRUE(res.predict.ok());
  MomentWorkspace wh(*x.h);
  Eigen::VectorXd mh(F);
  Eigen::MatrixXd Sh(F, F), C(D, F);
  ASSERT_TRUE(moments(*x.h, wh, x.m, x.P, true, mh, Sh, C).ok());
  const Eigen::MatrixXd S = Sh + x.Spi, Si = S.inverse();
  const Eigen::VectorXd r = x.pi - mh;
  const double ll_ref = -0.5 * r.dot(Si * r) - 0.5 * std::log(S.determinant()) - 0.5 * F * std::log(2 * M_PI);
  EXPECT_LE((mk - (x.m + C * Si * r)).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LE((Pk - (x.P - C * Si * C.transpose())).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(res.log_likelihood, ll_ref, 1e-10);
  EXPECT_EQ(ws.mp, x.m);  // the predicted belief it used, as after a step
  EXPECT_EQ(ws.Pp, x.P);

  const Eigen::VectorXd m_keep = mk;
  const Eigen::MatrixXd P_keep = Pk;
  Eigen::VectorXd bad = x.pi;
  bad(0) = std::nan("");
  EXPECT_EQ(update(model, ws, x.m, x.P, bad, x.Spi, mk, Pk).code, StepCode::non_finite_observation);
  EXPECT_EQ(update(model, ws, x.m, x.P, x.pi, -100.0 * Eigen::MatrixXd::Identity(F, F), mk, Pk).code,
            StepCode::innovation_not_pd);
  EXPECT_TRUE(mk == m_keep && Pk == P_keep);
  Eigen::VectorXd short_m(D - 1);
  EXPECT_THROW(update(model, ws, short_m, x.P, x.pi, x.Spi, mk, Pk), tandem::Error);
  EXPECT_THROW(update(model, ws, x.m, x.P, x.pi, x.Spi, short_m, Pk), tandem::Error);
  EXPECT_THROW(update(model, ws, x.m, x.P, x.pi.head(F - 1), x.Spi, mk, Pk), tandem::Error);
}

TEST(GpAdf, IndefiniteInnovationKeepsTheBelief) {
  const Fixture x = make_fixture(3, 2, 710);
  const GpAdfModel model(x.f, x.h);
  GpAdfWorkspace ws(model);
  Eigen::VectorXd m = x.m;
  Eigen::MatrixXd P = x.P;
  const StepResult res = step(model, ws, m, P, x.pi, -100.0 * Eigen::MatrixXd::Identity(2, 2));
  EXPECT_EQ(res.code, StepCode::innovation_not_pd);
  EXPECT_GT(res.jitter, 0.0);
  EXPECT_TRUE(std::isnan(res.log_likelihood));
  EXPECT_EQ(m, x.m);
  EXPECT_EQ(P, x.P);
}

TEST(GpAdf, SingularInnovationIsRescuedByJitter) {
  // Σ_π = −S_h + tiny: S is (numerically) singular but not strongly indefinite.
  const Fixture x = make_fixture(3, 2, 715);
  const GpAdfModel model(x.f, x.h);
  GpAdfWorkspace ws(model);
  Eigen::VectorXd m = x.m;
  Eigen::MatrixXd P = x.P;
  ASSERT_TRUE(step(model, ws, m, P, x.pi, x.Spi).ok());
  const Eigen::MatrixXd Sh = ws.Sh;
  m = x.m;
  P = x.P;
  Eigen::MatrixXd Spi = -Sh;
  Spi(0, 0) += 1e-3;  // S = diag(1e-3, 0) up to rounding
  const StepResult res = step(model, ws, m, P, x.pi, Spi);
  EXPECT_TRUE(res.ok() || res.code == StepCode::posterior_not_pd);
  EXPECT_GT(res.jitter, 0.0);
  EXPECT_LE(res.jitter, 1e-6 * std::abs(ws.S.diagonal().mean()) * 1.01 + 1e-300);
}

TEST(GpAdf, NonFiniteObservationKeepsTheBelief) {
  const Fixture x = make_fixture(3, 2, 720);
  const GpAdfModel model(x.f, x.h);
  GpAdfWorkspace ws(model);
  Eigen::VectorXd m = x.m, pi = x.pi;
  Eigen::MatrixXd P = x.P;
  pi(1) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(step(model, ws, m, P, pi, x.Spi).code, StepCode::non_finite_observation);
  EXPECT_EQ(m, x.m);
  EXPECT_EQ(P, x.P);
}

// §11.4: far from h's data the update is (almost) void and flagged; delta targets keep the state.
TEST(GpAdf, OutOfSupportIsFlaggedAndTheUpdateIsVoid) {
  const int D = 3, F = 2;
  const Fixture x = make_fixture(D, F, 730);
  const GpAdfModel model(x.f, x.h);
  GpAdfWorkspace ws(model);
  Eigen::VectorXd m = Eigen::VectorXd::Constant(D, 30.0);
  Eigen::MatrixXd P = 0.01 * Eigen::MatrixXd::Identity(D, D);
  const StepResult res = step(model, ws, m, P, x.pi, x.Spi);
  ASSERT_TRUE(res.ok());
  EXPECT_TRUE(res.out_of_support);
  EXPECT_EQ(res.update.out_of_support, F);
  EXPECT_LE((m - ws.mp).cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LE((P - ws.Pp).cwiseAbs().maxCoeff(), 1e-10);
  // Delta targets far from f's data: M_Δ → m0 (prior mean of the increment), V_Δ → α² + σ_n².
  for (int a = 0; a < D; ++a) {
    EXPECT_NEAR(ws.mp(a), 30.0 + x.f->mean()(a), 1e-10);
    EXPECT_NEAR(ws.Pp(a, a), 0.01 + x.f->signal_var(a) + x.f->noise_var(a), 1e-10);
  }
}

TEST(GpAdf, LookaheadEqualsRepeatedPrediction) {
  const int D = 3;
  const Fixture x = make_fixture(D, 2, 740);
  for (Targets t : {Targets::delta, Targets::absolute}) {
    const GpAdfModel model(x.f, x.h, t);
    GpAdfWorkspace ws(model);
    const int k = 4;
    Eigen::MatrixXd means(D, k), covs(D, k * D);
    const LookaheadResult la = lookahead(model, ws, x.m, x.P, means, covs);
    ASSERT_TRUE(la.ok());
    EXPECT_EQ(la.steps, k);
    // Reference: k independent moment calls chained by (P1)/(P2) written out here.
    MomentWorkspace wf(*x.f);
    Eigen::VectorXd m = x.m, M(D);
    Eigen::MatrixXd P = x.P, V(D, D), C(D, D);
    for (int j = 0; j < k; ++j) {
      ASSERT_TRUE(moments(*x.f, wf, m, P, true, M, V, C).ok());
      if (t == Targets::delta) {
        m += M;
        P = (P + V + C + C.transpose()).eval();
        P = (0.5 * (P + P.transpose())).eval();
      } else {
        m = M;
        P = V;
      }
      EXPECT_LE((means.col(j) - m).cwiseAbs().maxCoeff(), 1e-12);
      EXPECT_LE((covs.middleCols(j * D, D) - P).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
}

TEST(GpAdf, ModelRejectsMismatchedGps) {
  auto f = std::make_shared<const GpModel>(tandem::test::make_gp(10, 3, 3, 1));
  auto h2 = std::make_shared<const GpModel>(tandem::test::make_gp(10, 2, 2, 2));
  auto f32 = std::make_shared<const GpModel>(tandem::test::make_gp(10, 3, 2, 3));
  EXPECT_THROW(GpAdfModel(f, h2), tandem::Error);
  EXPECT_THROW(GpAdfModel(f32, f), tandem::Error);
  EXPECT_THROW(GpAdfModel(nullptr, f), tandem::Error);
}

// predict() into the caller's buffers, then update() from them, is step() bit for bit, with and
// without the worker thread; also when the update runs in another workspace than the prediction
// (no state is carried between the two halves but the predicted belief), from a strided block,
// and with the output aliasing the input.
TEST(GpAdf, PredictThenUpdateIsStepBitForBit) {
  const int D = 7, F = 3;
  auto f = std::make_shared<const GpModel>(tandem::test::make_gp(41, D, D, 43));
  auto h = std::make_shared<const GpModel>(tandem::test::make_gp(29, D, F, 44));
  const GpAdfModel model(f, h);
  std::mt19937_64 rng(45);
  const Eigen::MatrixXd obs = 0.5 * tandem::test::randn(F, 8, rng);
  const Eigen::MatrixXd Spi = tandem::test::random_cov(F, 0.2, rng);
  const Eigen::VectorXd m0 = 0.2 * tandem::test::randn(D, 1, rng);
  const Eigen::MatrixXd P0 = tandem::test::random_cov(D, 0.3, rng);
  GpAdfWorkspace ref_ws(model), wd(model), wd2(model, 2), other(model);
  Eigen::VectorXd m_ref = m0;
  Eigen::MatrixXd P_ref = P0;
  Eigen::VectorXd m[3] = {m0, m0, m0};
  Eigen::MatrixXd P[3] = {P0, P0, P0};
  Eigen::VectorXd mp(D);
  Eigen::MatrixXd big = Eigen::MatrixXd::Constant(D + 3, D + 2, 7.0);  // P_pred as a strided block
  int out_of_support = 0;
  for (int k = 0; k < 8; ++k) {
    const StepResult r = step(model, ref_ws, m_ref, P_ref, obs.col(k), Spi);
    ASSERT_TRUE(r.ok());
    out_of_support += r.out_of_support;
    StepResult u[3];
    auto split = [&](GpAdfWorkspace& ws_pred, GpAdfWorkspace& ws_upd, int v) {
      auto Pp = big.block(1, 2, D, D);
      ASSERT_TRUE(predict(model, ws_pred, m[v], P[v], mp, Pp).ok());
      u[v] = update(model, ws_upd, mp, Pp, obs.col(k), Spi, m[v], P[v]);
    };
    split(wd, wd, 0);
    split(wd2, wd2, 1);
    split(wd, other, 2);
    for (int v = 0; v < 3; ++v) {
      ASSERT_TRUE(u[v].ok()) << "variant " << v;
      EXPECT_TRUE(m[v] == m_ref && P[v] == P_ref) << "variant " << v << " step " << k << "\n"
                                                  << (m[v] - m_ref).transpose() << "\n" << P[v] - P_ref;
      EXPECT_EQ(u[v].log_likelihood, r.log_likelihood);
      EXPECT_EQ(u[v].jitter, r.jitter);
      EXPECT_EQ(u[v].update.clamped_variances, r.update.clamped_variances);
      EXPECT_EQ(u[v].update.out_of_support, r.update.out_of_support);
    }
  }
  // The predicted belief may also be the output (m_out, P_out aliasing m_pred, P_pred).
  Eigen::VectorXd ma = m0, ms = m0;
  Eigen::MatrixXd Pa = P0, Ps = P0;
  ASSERT_TRUE(step(model, ref_ws, ms, Ps, obs.col(0), Spi).ok());
  ASSERT_TRUE(predict(model, wd2, ma, Pa, ma, Pa).ok());
  ASSERT_TRUE(update(model, wd2, ma, Pa, obs.col(0), Spi, ma, Pa).ok());
  EXPECT_TRUE(ma == ms && Pa == Ps);
  EXPECT_EQ(out_of_support, 0);
}

// A workspace serves models of its own dimensions only, and takes 1 or 2 threads.
TEST(GpAdf, WorkspaceRejectsOtherDimensionsAndThreadCounts) {
  auto f = std::make_shared<const GpModel>(tandem::test::make_gp(10, 3, 3, 36));
  auto h = std::make_shared<const GpModel>(tandem::test::make_gp(10, 3, 2, 37));
  auto h1 = std::make_shared<const GpModel>(tandem::test::make_gp(10, 3, 1, 38));
  const GpAdfModel model(f, h), other(f, h1);
  EXPECT_THROW((GpAdfWorkspace(model, 0)), tandem::Error);
  EXPECT_THROW((GpAdfWorkspace(model, 3)), tandem::Error);
  GpAdfWorkspace ws(other);
  EXPECT_FALSE(ws.fits(model));
  Eigen::VectorXd m = Eigen::VectorXd::Zero(3), pi = Eigen::VectorXd::Zero(2);
  Eigen::MatrixXd P = Eigen::MatrixXd::Identity(3, 3), Spi = Eigen::MatrixXd::Zero(2, 2);
  EXPECT_THROW(step(model, ws, m, P, pi, Spi), tandem::Error);
  EXPECT_THROW(predict(model, ws, m, P, m, P), tandem::Error);
}

// Static outputs of f (β ≡ 0: constant targets, like a phase rate's or a style coordinate's
// increments) are left out of moment matching and filled in analytically; against the full
// moments of the same f: M and C exactly, V to α² (the documented upper bound), and a step
// through both agrees to that order.
TEST(GpAdf, StaticOutputsOfFMatchTheFullMoments) {
  const int D = 4, F = 2;
  const tandem::gp::GpModel g = tandem::test::make_gp(25, D, D, 800);
  Eigen::MatrixXd Y = g.targets();
  Eigen::VectorXd mean = g.mean();
  tandem::gp::GpHyper h = g.hyper();
  for (const int a : {1, 3}) {  // constant targets with the constant as prior mean: β_a = 0
    Y.col(a).setConstant(0.25 * a);
    mean(a) = 0.25 * a;
    h.log_sf(a) = std::log(1e-6);
    h.log_sn(a) = std::log(1e-7);
  }
  auto f = std::make_shared<const GpModel>(g.inputs(), Y, h, mean);
  auto hm = std::make_shared<const GpModel>(tandem::test::make_gp(25, D, F, 801));
  const std::vector<Targets> conv = {Targets::absolute, Targets::delta, Targets::absolute, Targets::delta};
  const GpAdfModel model(f, hm, conv);
  ASSERT_EQ(model.static_outputs(), (std::vector<int>{1, 3}));
  EXPECT_EQ(model.moment_outputs(), (std::vector<int>{0, 2}));
  EXPECT_EQ(model.f_moments().e(), 2);

  std::mt19937_64 rng(802);
  const Eigen::VectorXd m = 0.3 * tandem::test::randn(D, 1, rng);
  const Eigen::MatrixXd P = tandem::test::random_cov(D, 0.4, rng);
  GpAdfWorkspace ws(model);
  Eigen::VectorXd mp(D);
  Eigen::MatrixXd Pp(D, D);
  ASSERT_TRUE(predict(model, ws, m, P, mp, Pp).ok());
  // Reference: full moments of f, then the mixed predict formula by hand.
  tandem::filter::MomentWorkspace wf(*f);
  Eigen::VectorXd M(D);
  Eigen::MatrixXd V(D, D), C(D, D);
  ASSERT_TRUE(tandem::filter::moments(*f, wf, m, P, true, M, V, C).ok());
  EXPECT_EQ(ws.Mf, M);
  EXPECT_LT((ws.Cf - C).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((ws.Vf - V).cwiseAbs().maxCoeff(), 1.1e-12);  // α² = 1e-12
  for (const int a : {1, 3}) EXPECT_GE(ws.Vf(a, a), V(a, a));  // an upper bound
  const Eigen::Vector4d c(0, 1, 0, 1);
  Eigen::VectorXd mref = c.cwiseProduct(m) + M;
  Eigen::MatrixXd Pref = c.asDiagonal() * P * c.asDiagonal();
  Pref += V + c.asDiagonal() * C + C.transpose() * c.asDiagonal();
  EXPECT_LT((mp - mref).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_LT((Pp - 0.5 * (Pref + Pref.transpose())).cwiseAbs().maxCoeff(), 2e-12);
  // The split step (as tandemd runs this kind of model: mixed conventions, static outputs) is
  // the step bit for bit.
  const Eigen::VectorXd pi = 0.3 * tandem::test::randn(F, 1, rng);
  const Eigen::MatrixXd Spi = tandem::test::random_cov(F, 0.2, rng);
  Eigen::VectorXd ms = m, mu(D);
  Eigen::MatrixXd Ps = P, Pu(D, D);
  GpAdfWorkspace ws2(model);
  const StepResult rs = step(model, ws, ms, Ps, pi, Spi);
  const StepResult ru = update(model, ws2, mp, Pp, pi, Spi, mu, Pu);
  ASSERT_TRUE(rs.ok() && ru.ok());
  EXPECT_TRUE(ms == mu && Ps == Pu);
  EXPECT_EQ(rs.log_likelihood, ru.log_likelihood);
}
