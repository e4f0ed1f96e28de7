// The fixed-size <7,3> workspaces and the dynamic ones run one implementation: their results
// are bit-identical. So are the results with and without the worker thread (the split of the
// output pairs is fixed). Checked on moments (general and shared path) and on filter steps.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <memory>

#include "filter/gp_reference.hpp"
#include "tandem/core/error.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/filter/moment_matching.hpp"

using namespace tandem::filter;

namespace {

template <typename WS>
void run_moments(const tandem::gp::GpModel& g, WS& ws, const Eigen::VectorXd& mu, const Eigen::MatrixXd& S,
                 Eigen::VectorXd& M, Eigen::MatrixXd& V, Eigen::MatrixXd& C) {
  M.resize(g.e());
  V.resize(g.e(), g.e());
  C.resize(g.d(), g.e());
  ASSERT_TRUE(moments(g, ws, mu, S, true, M, V, C).ok());
}

}  // namespace

TEST(FixedSize, MomentsBitIdenticalToDynamicAndThreaded) {
  for (bool shared : {false, true}) {
    const auto g = tandem::test::make_gp(37, 7, 3, 31, shared);  // N odd: masked tails
    std::mt19937_64 rng(32);
    const Eigen::VectorXd mu = 0.4 * tandem::test::randn(7, 1, rng);
    const Eigen::MatrixXd S = tandem::test::random_cov(7, 0.5, rng);
    WorkerThread worker;
    MomentWorkspace wd(g);
    MomentWorkspaceT<7, 3> wfix(g), wthr(g, &worker);
    Eigen::VectorXd M1, M2, M3;
    Eigen::MatrixXd V1, V2, V3, C1, C2, C3;
    run_moments(g, wd, mu, S, M1, V1, C1);
    run_moments(g, wfix, mu, S, M2, V2, C2);
    run_moments(g, wthr, mu, S, M3, V3, C3);
    EXPECT_TRUE(M1 == M2 && V1 == V2 && C1 == C2) << "shared " << shared << "\n" << (M1 - M2).transpose() << "\n" << C1 - C2;
    EXPECT_TRUE(M1 == M3 && V1 == V3 && C1 == C3) << "shared " << shared << "\n" << V1 - V3;
  }
}

TEST(FixedSize, DynamicsMomentsBitIdentical) {
  const auto g = tandem::test::make_gp(41, 7, 7, 33);
  std::mt19937_64 rng(38);
  const Eigen::VectorXd mu = 0.4 * tandem::test::randn(7, 1, rng);
  const Eigen::MatrixXd S = tandem::test::random_cov(7, 0.5, rng);
  MomentWorkspace wd(g);
  MomentWorkspaceT<7, 7> wfix(g);
  Eigen::VectorXd M1, M2;
  Eigen::MatrixXd V1, V2, C1, C2;
  run_moments(g, wd, mu, S, M1, V1, C1);
  run_moments(g, wfix, mu, S, M2, V2, C2);
  EXPECT_TRUE(M1 == M2) << (M1 - M2).transpose();
  EXPECT_TRUE(V1 == V2) << V1 - V2;
  EXPECT_TRUE(C1 == C2) << C1 - C2;
}

TEST(FixedSize, StepsBitIdenticalToDynamicAndThreaded) {
  const int D = 7, F = 3;
  auto f = std::make_shared<const tandem::gp::GpModel>(tandem::test::make_gp(41, D, D, 33));
  auto h = std::make_shared<const tandem::gp::GpModel>(tandem::test::make_gp(29, D, F, 34));
  const GpAdfModel model(f, h);
  std::mt19937_64 rng(35);
  const Eigen::MatrixXd obs = 0.5 * tandem::test::randn(F, 8, rng);
  const Eigen::MatrixXd Spi = tandem::test::random_cov(F, 0.2, rng);
  const Eigen::VectorXd m0 = 0.2 * tandem::test::randn(D, 1, rng);
  const Eigen::MatrixXd P0 = tandem::test::random_cov(D, 0.3, rng);
  GpAdfWorkspace wd(model), wd2(model, 2);
  GpAdfWorkspaceT<7, 3> wf(model), wf2(model, 2);
  EXPECT_EQ(wd2.threads(), 2);
  Eigen::VectorXd m[4] = {m0, m0, m0, m0};
  Eigen::MatrixXd P[4] = {P0, P0, P0, P0};
  for (int k = 0; k < 8; ++k) {
    const StepResult r0 = step(model, wd, m[0], P[0], obs.col(k), Spi);
    const StepResult r1 = step(model, wd2, m[1], P[1], obs.col(k), Spi);
    const StepResult r2 = step(model, wf, m[2], P[2], obs.col(k), Spi);
    const StepResult r3 = step(model, wf2, m[3], P[3], obs.col(k), Spi);
    ASSERT_TRUE(r0.ok() && r1.ok() && r2.ok() && r3.ok());
    for (int v = 1; v < 4; ++v) {
      EXPECT_TRUE(m[v] == m[0] && P[v] == P[0]) << "variant " << v << " step " << k << "\n"
                                                << (m[v] - m[0]).transpose() << "\n" << P[v] - P[0];
    }
    EXPECT_EQ(r0.log_likelihood, r1.log_likelihood);
    EXPECT_EQ(r0.log_likelihood, r2.log_likelihood);
    EXPECT_EQ(r0.log_likelihood, r3.log_likelihood);
  }
  Eigen::MatrixXd means0(D, 4), covs0(D, 4 * D), means1(D, 4), covs1(D, 4 * D);
  ASSERT_TRUE(lookahead(model, wd, m[0], P[0], means0, covs0).ok());
  ASSERT_TRUE(lookahead(model, wf2, m[0], P[0], means1, covs1).ok());
  EXPECT_TRUE(means0 == means1 && covs0 == covs1);
}

// predict() into the caller's buffers, then update() from them, is step() bit for bit, for the
// dynamic and the fixed-size <7,3> workspace, with and without the worker thread; also when the
// update runs in another workspace than the prediction (no state is carried between the two
// halves but the predicted belief), from a strided block, and with the output aliasing the input.
TEST(FixedSize, PredictThenUpdateIsStepBitForBit) {
  const int D = 7, F = 3;
  auto f = std::make_shared<const tandem::gp::GpModel>(tandem::test::make_gp(41, D, D, 43));
  auto h = std::make_shared<const tandem::gp::GpModel>(tandem::test::make_gp(29, D, F, 44));
  const GpAdfModel model(f, h);
  std::mt19937_64 rng(45);
  const Eigen::MatrixXd obs = 0.5 * tandem::test::randn(F, 8, rng);
  const Eigen::MatrixXd Spi = tandem::test::random_cov(F, 0.2, rng);
  const Eigen::VectorXd m0 = 0.2 * tandem::test::randn(D, 1, rng);
  const Eigen::MatrixXd P0 = tandem::test::random_cov(D, 0.3, rng);
  GpAdfWorkspace ref_ws(model), wd(model), wd2(model, 2), other(model);
  GpAdfWorkspaceT<7, 3> wf(model), wf2(model, 2);
  Eigen::VectorXd m_ref = m0;
  Eigen::MatrixXd P_ref = P0;
  Eigen::VectorXd m[5] = {m0, m0, m0, m0, m0};
  Eigen::MatrixXd P[5] = {P0, P0, P0, P0, P0};
  Eigen::VectorXd mp(D);
  Eigen::MatrixXd big = Eigen::MatrixXd::Constant(D + 3, D + 2, 7.0);  // P_pred as a strided block
  int out_of_support = 0;
  for (int k = 0; k < 8; ++k) {
    const StepResult r = step(model, ref_ws, m_ref, P_ref, obs.col(k), Spi);
    ASSERT_TRUE(r.ok());
    out_of_support += r.out_of_support;
    StepResult u[5];
    auto split = [&](auto& ws_pred, auto& ws_upd, int v) {
      auto Pp = big.block(1, 2, D, D);
      ASSERT_TRUE(predict(model, ws_pred, m[v], P[v], mp, Pp).ok());
      u[v] = update(model, ws_upd, mp, Pp, obs.col(k), Spi, m[v], P[v]);
    };
    split(wd, wd, 0);
    split(wd2, wd2, 1);
    split(wf, wf, 2);
    split(wf2, wf2, 3);
    split(wd, other, 4);
    for (int v = 0; v < 5; ++v) {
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
  ASSERT_TRUE(predict(model, wf2, ma, Pa, ma, Pa).ok());
  ASSERT_TRUE(update(model, wf2, ma, Pa, obs.col(0), Spi, ma, Pa).ok());
  EXPECT_TRUE(ma == ms && Pa == Ps);
  EXPECT_EQ(out_of_support, 0);
}

TEST(FixedSize, RejectsAModelOfOtherDimensions) {
  auto f = std::make_shared<const tandem::gp::GpModel>(tandem::test::make_gp(10, 3, 3, 36));
  auto h = std::make_shared<const tandem::gp::GpModel>(tandem::test::make_gp(10, 3, 2, 37));
  const GpAdfModel model(f, h);
  EXPECT_THROW((GpAdfWorkspaceT<7, 3>(model)), tandem::Error);
  EXPECT_THROW((MomentWorkspaceT<7, 3>(*f)), tandem::Error);
  EXPECT_THROW((GpAdfWorkspace(model, 3)), tandem::Error);
}
