// TrainOptions::shared_length_scales (issue 19): one length-scale vector per GP's trained
// outputs, so that the moment matching builds one exponent matrix per GP instead of one per
// output pair. Checked: the trained GPs share their geometry; their moments equal the general
// per-pair path's and a Monte Carlo estimate; the budget buys more points; the file keeps it.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "model_fixture.hpp"
#include "tandem/filter/moment_matching.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/model/step_cost.hpp"
#include "tandem/model/training.hpp"

using namespace tandem;

namespace {

const model::Bundle& shared_bundle() {
  static const model::Bundle b = [] {
    model::TrainOptions o = test::small_train_options();
    o.shared_length_scales = true;
    io::Manifest m = io::load_manifest(test::synthetic_manifest());
    m.tasks.resize(1);
    return model::train_bundle(m, o, "test");
  }();
  return b;
}

struct Moments {
  Eigen::VectorXd M;
  Eigen::MatrixXd V, C;
};

Moments moments_of(const gp::GpModel& g, const Eigen::VectorXd& mu, const Eigen::MatrixXd& S, bool shared_path) {
  filter::MomentWorkspace ws(g);
  ws.use_shared_geometry = shared_path;
  Moments r{Eigen::VectorXd(g.e()), Eigen::MatrixXd(g.e(), g.e()), Eigen::MatrixXd(g.d(), g.e())};
  EXPECT_TRUE(filter::moments(g, ws, mu, S, true, r.M, r.V, r.C).ok());
  return r;
}

}  // namespace

TEST(SharedLengthScales, TrainedGpsShareOneGeometry) {
  const model::Bundle& b = shared_bundle();
  EXPECT_TRUE(b.training.shared_length_scales);
  const model::TaskModel& t = b.tasks[0];
  EXPECT_TRUE(t.filter->h().shared_length_scales());
  EXPECT_TRUE(t.filter->f_moments().shared_length_scales()) << "f's moment-matched outputs (the joints)";
  EXPECT_GE(t.filter->f_moments().e(), 2);
  // The exact model of the same data does not share (the reference it is compared with).
  EXPECT_FALSE(test::small_bundle().tasks[0].filter->h().shared_length_scales());
  test::TempFile file("shared.json", "");
  model::save_bundle(b, file.path());
  const model::Bundle back = model::load_bundle(file.path());
  EXPECT_TRUE(back.training.shared_length_scales);
  EXPECT_TRUE(back.tasks[0].filter->h().shared_length_scales());
  EXPECT_TRUE(test::same_bits(back.tasks[0].filter->h().hyper().log_ell, t.filter->h().hyper().log_ell));
}

TEST(SharedLengthScales, MomentsEqualTheGeneralPathAndMonteCarlo) {
  const model::TaskModel& t = shared_bundle().tasks[0];
  const gp::GpModel& h = t.filter->h();
  const Eigen::VectorXd mu = h.inputs().colwise().mean().transpose();
  // A belief spread over a tenth of each input's training range (wide enough for Monte Carlo to
  // see the non-linearity, inside the data).
  const Eigen::MatrixXd Xc = h.inputs().rowwise() - mu.transpose();
  const Eigen::VectorXd var = Xc.array().square().colwise().mean().transpose();
  const Eigen::MatrixXd S = Eigen::MatrixXd((0.01 * var.array() + 1e-9).matrix().asDiagonal());
  const Moments a = moments_of(h, mu, S, true), g = moments_of(h, mu, S, false);
  EXPECT_TRUE(a.M.isApprox(g.M, 1e-10));
  EXPECT_TRUE(a.V.isApprox(g.V, 1e-9));
  EXPECT_TRUE(a.C.isApprox(g.C, 1e-9));
  // Monte Carlo of y = h(x) + noise, x ~ N(mu, S): E[y], Cov[y] = Var[m(x)] + E[v(x)] + σ_n².
  std::mt19937_64 rng(11);
  const Eigen::MatrixXd L = S.llt().matrixL();
  const int K = test::kMcPerBatch * 4, E = h.e();
  Eigen::MatrixXd means(K, E);
  Eigen::VectorXd ev = Eigen::VectorXd::Zero(E), m(E), v(E);
  for (int k = 0; k < K; ++k) {
    const Eigen::VectorXd x = mu + L * test::randn(h.d(), 1, rng);
    h.predict(x, m, v);
    means.row(k) = m.transpose();
    ev += v / K;
  }
  const Eigen::RowVectorXd mc_mean = means.colwise().mean();
  const Eigen::MatrixXd centred = means.rowwise() - mc_mean;
  for (int c = 0; c < E; ++c) {
    const double var_m = centred.col(c).squaredNorm() / (K - 1);
    const double se = std::sqrt(var_m / K);
    EXPECT_NEAR(a.M(c), mc_mean(c), 5 * se + 1e-12) << "mean " << c;
    const double mc_var = var_m + ev(c) + h.noise_var(c);
    const double se_var = std::sqrt(2.0 / K) * var_m + 1e-12;  // Gaussian approximation of Var's SE
    EXPECT_NEAR(a.V(c, c), mc_var, 5 * se_var + 0.02 * mc_var) << "variance " << c;
  }
}

TEST(SharedLengthScales, TheBudgetBuysMorePoints) {
  const model::StepCostModel c;
  for (double budget : {500.0, 2500.0}) {
    const model::PointBudget exact = model::points_for_budget(c, budget, 10, 3, 100000, 100000, 5000, 10, 7);
    const model::PointBudget shared = model::points_for_budget(c, budget, 10, 3, 100000, 100000, 5000, 10, 7, true);
    EXPECT_LE(shared.estimated_step_us, budget);
    EXPECT_GT(shared.n_f, 2 * exact.n_f) << budget;  // 28 pair matrices become one
    EXPECT_GT(shared.n_h, exact.n_h) << budget;
    const double half = 0.5 * (budget - c.step_us(0, 0, 10, 3, 7, true));
    EXPECT_GT(c.moments_us(shared.n_f + 1, 10, 7, true), half);
  }
}
