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

TEST(FixedSize, RejectsAModelOfOtherDimensions) {
  auto f = std::make_shared<const tandem::gp::GpModel>(tandem::test::make_gp(10, 3, 3, 36));
  auto h = std::make_shared<const tandem::gp::GpModel>(tandem::test::make_gp(10, 3, 2, 37));
  const GpAdfModel model(f, h);
  EXPECT_THROW((GpAdfWorkspaceT<7, 3>(model)), tandem::Error);
  EXPECT_THROW((MomentWorkspaceT<7, 3>(*f)), tandem::Error);
  EXPECT_THROW((GpAdfWorkspace(model, 3)), tandem::Error);
}
