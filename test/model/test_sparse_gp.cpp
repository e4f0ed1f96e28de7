// TrainOptions::sparse (issue 19): the points the budget allows become FITC inducing inputs
// conditioned on the whole pool. Checked: the trained GPs keep the exact model's points,
// length-scales, f's noise and the static outputs (h's noise has its own κ, calibrated on sparse
// fold models) and are conditioned on every grid point; their predictions equal the dense
// N-dimensional FITC formulas; the moments equal Monte Carlo over those formulas; the filter
// follows the demonstrated robot as the exact model does; the file keeps it bit for bit and
// refuses a damaged or unknown posterior; with shared length-scales the one-geometry path gives
// the general path's moments.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "filter/gp_reference.hpp"
#include "model_fixture.hpp"
#include "tandem/core/error.hpp"
#include "tandem/filter/moment_matching.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "tandem/model/training.hpp"

using namespace tandem;
using json = nlohmann::json;

namespace {

model::Bundle train_one_task(bool sparse) {
  model::TrainOptions o = test::small_train_options();
  o.sparse = sparse;
  io::Manifest m = io::load_manifest(test::synthetic_manifest());
  m.tasks.resize(1);
  return model::train_bundle(m, o, "test");
}

const model::Bundle& sparse_bundle() {
  static const model::Bundle b = train_one_task(true);
  return b;
}

Eigen::MatrixXd first_human(const model::Bundle& b) {
  const io::Manifest m = io::load_manifest(test::synthetic_manifest());
  return model::resample(io::load_task(m, 0).human[0], b.period);
}

// Joint RMSE of the filter on task 0's demonstration r against the recorded robot.
double joint_rmse(const model::Bundle& b, int r) {
  const io::Manifest m = io::load_manifest(test::synthetic_manifest());
  const io::PairedDemonstrations p = io::load_task(m, 0);
  const Eigen::MatrixXd obs = model::resample(p.human[static_cast<size_t>(r)], b.period);
  const Eigen::MatrixXd q = model::resample(p.robot[static_cast<size_t>(r)], b.period);
  const model::FilteredSequence f = model::filter_sequence(b.tasks[0], obs, 1e-6 * Eigen::MatrixXd::Identity(3, 3));
  const Eigen::Index T = std::min(q.rows(), f.mean.rows()), J = q.cols();
  return std::sqrt((f.mean.topLeftCorner(T, J) - q.topRows(T)).squaredNorm() / double(T * J));
}

}  // namespace

TEST(SparseGp, TrainedGpsAreTheExactPointsConditionedOnThePool) {
  const model::Bundle& b = sparse_bundle();
  const model::Bundle exact = train_one_task(false);
  EXPECT_TRUE(b.training.sparse);
  const filter::GpAdfModel &s = *b.tasks[0].filter, &e = *exact.tasks[0].filter;
  for (const auto& [gs, ge] : {std::pair{&s.f(), &e.f()}, std::pair{&s.h(), &e.h()}}) {
    EXPECT_TRUE(gs->sparse());
    EXPECT_FALSE(ge->sparse());
    EXPECT_EQ(gs->n(), ge->n());  // the step's cost: the same support
    EXPECT_TRUE(test::same_bits(gs->inputs(), ge->inputs()));
    EXPECT_TRUE(test::same_bits(gs->hyper().log_ell, ge->hyper().log_ell));
    EXPECT_GT(gs->n_data(), 5 * gs->n()) << "conditioned on the pool, not on the chosen points";
  }
  // f's noise is the exact model's; h's differs by its own κ, calibrated on sparse fold models.
  EXPECT_TRUE(test::same_bits(s.f().hyper().log_sn, e.f().hyper().log_sn));
  const double ks = b.tasks[0].noise_inflation, ke = exact.tasks[0].noise_inflation;
  EXPECT_GE(ks, 1.0);
  for (int c = 0; c < s.h().e(); ++c)
    EXPECT_NEAR(s.h().hyper().log_sn(c) - e.h().hyper().log_sn(c), 0.5 * std::log(ks / ke), 1e-12);
  EXPECT_EQ(s.f().n_data(), b.tasks[0].f_record.pool);
  EXPECT_EQ(s.h().n_data(), b.tasks[0].h_record.pool);
  EXPECT_EQ(s.static_outputs(), e.static_outputs());  // the rate and style stay static
  EXPECT_FALSE(s.static_outputs().empty());
  // Predictions = the dense FITC formulas over the whole pool, at pool points and beside them.
  for (const gp::GpModel* g : {&s.f(), &s.h()}) {
    Eigen::MatrixXd Xs(g->d(), 6);
    for (int k = 0; k < 6; ++k) Xs.col(k) = g->data_inputs().row(k * (g->n_data() - 1) / 5).transpose();
    Xs.col(5) += 0.05 * Xs.col(5).cwiseAbs();
    Eigen::MatrixXd mean_ref, var_ref;
    test::fitc_dense_points(*g, Xs, mean_ref, var_ref);
    for (int k = 0; k < 6; ++k) {
      Eigen::VectorXd m(g->e()), v(g->e());
      g->predict(Xs.col(k), m, v);
      for (int a = 0; a < g->e(); ++a) {
        EXPECT_NEAR(m(a), mean_ref(a, k), 1e-7 * (1.0 + std::abs(mean_ref(a, k)))) << "point " << k << " output " << a;
        EXPECT_NEAR(v(a), std::max(0.0, var_ref(a, k)), 1e-7 * g->signal_var(a)) << "point " << k << " output " << a;
      }
    }
  }
  // f without its static outputs (what the moment matching runs) is the same sparse posterior.
  ASSERT_FALSE(s.moment_outputs().empty());
  EXPECT_TRUE(s.f_moments().sparse());
  EXPECT_EQ(s.f_moments().n_data(), s.f().n_data());
  for (size_t i = 0; i < s.moment_outputs().size(); ++i)
    EXPECT_TRUE(test::same_bits(s.f_moments().beta().col(static_cast<Eigen::Index>(i)),
                                s.f().beta().col(s.moment_outputs()[i])));
  // And the filter follows the demonstrated robot as the exact model does (within 2× + 0.01 rad
  // on two demonstrations; a wrongly assembled posterior is off by ten times that).
  for (int r : {0, 3}) {
    const double rs = joint_rmse(b, r), re = joint_rmse(exact, r);
    EXPECT_TRUE(std::isfinite(rs));
    EXPECT_LE(rs, 2.0 * re + 0.01) << "demonstration " << r << ": sparse " << rs << " rad, exact " << re;
  }
}

TEST(SparseGp, MomentsEqualMonteCarloOverTheDenseFormulas) {
  const gp::GpModel& h = sparse_bundle().tasks[0].filter->h();
  const Eigen::VectorXd mu = h.data_inputs().colwise().mean().transpose();
  const Eigen::MatrixXd Xc = h.data_inputs().rowwise() - mu.transpose();
  const Eigen::VectorXd var = Xc.array().square().colwise().mean().transpose();
  const Eigen::MatrixXd S = Eigen::MatrixXd((0.01 * var.array() + 1e-9).matrix().asDiagonal());
  filter::MomentWorkspace ws(h);
  Eigen::VectorXd M(h.e());
  Eigen::MatrixXd V(h.e(), h.e()), C(h.d(), h.e());
  ASSERT_TRUE(filter::moments(h, ws, mu, S, true, M, V, C).ok());
  const auto mc = test::mc_moments(
      h, mu, S, true, 40, test::kMcPerBatch, 5, [](const Eigen::VectorXd&, const Eigen::MatrixXd&, const Eigen::MatrixXd&) {},
      [](const gp::GpModel& g, const Eigen::MatrixXd& Xs, Eigen::MatrixXd& mean, Eigen::MatrixXd& v) {
        test::fitc_dense_points(g, Xs, mean, v);
      });
  for (int a = 0; a < h.e(); ++a) {
    EXPECT_NEAR(M(a), mc.M(a), 5 * mc.se_M(a) + 1e-12) << "mean " << a;
    for (int c = 0; c < h.e(); ++c) EXPECT_NEAR(V(a, c), mc.V(a, c), 5 * mc.se_V(a, c) + 1e-12) << "V " << a << c;
  }
}

TEST(SparseGp, TheFileKeepsItAndRefusesADamagedPosterior) {
  const model::Bundle& b = sparse_bundle();
  test::TempFile file("sparse.json", "");
  model::save_bundle(b, file.path());
  const model::Bundle back = model::load_bundle(file.path());
  EXPECT_TRUE(back.training.sparse);
  const gp::GpModel &g = b.tasks[0].filter->f(), &l = back.tasks[0].filter->f();
  EXPECT_TRUE(l.sparse());
  EXPECT_EQ(l.n_data(), g.n_data());
  EXPECT_TRUE(test::same_bits(l.beta(), g.beta()));
  EXPECT_TRUE(test::same_bits(l.inv_gram(0), g.inv_gram(0)));
  const Eigen::MatrixXd obs = first_human(b), Sp = 1e-6 * Eigen::MatrixXd::Identity(3, 3);
  EXPECT_TRUE(test::same_bits(model::filter_sequence(b.tasks[0], obs, Sp).mean,
                              model::filter_sequence(back.tasks[0], obs, Sp).mean));
  auto load_damaged = [&](auto&& damage) -> std::string {
    json j = json::parse(test::read_file(file.path()));
    damage(j);
    test::TempFile d("sparse_bad.json", j.dump());
    try {
      model::load_bundle(d.path());
    } catch (const Error& e) {
      return e.what();
    }
    return "(loaded)";
  };
  EXPECT_NE(load_damaged([](json& j) { j["tasks"][0]["h"]["posterior"] = "dtc"; }).find("unknown posterior 'dtc'"),
            std::string::npos);
  EXPECT_NE(load_damaged([](json& j) { j["tasks"][0]["h"].erase("X_data"); }).find("X_data"), std::string::npos);
  // Other hyper-parameters than the file's β was computed with: the loader rebuilds and compares.
  EXPECT_NE(load_damaged([](json& j) {
              json& sn = j["tasks"][0]["h"]["log_sn"][0];
              sn = sn.get<double>() + 0.1;
            }).find("does not match"),
            std::string::npos);
  EXPECT_NE(load_damaged([](json& j) { j["tasks"][0]["h"]["n_data"] = 3; }).find("n_data"), std::string::npos);
}

// The two options together: the sparse f's moment-matched outputs share one geometry, so the
// step builds one exponent matrix for them, and that path gives the general path's moments.
TEST(SparseGp, CombinesWithSharedLengthScales) {
  model::TrainOptions o = test::small_train_options();
  o.sparse = true;
  o.shared_length_scales = true;
  io::Manifest m = io::load_manifest(test::synthetic_manifest());
  m.tasks.resize(1);
  const model::Bundle b = model::train_bundle(m, o, "test");
  const filter::GpAdfModel& t = *b.tasks[0].filter;
  for (const gp::GpModel* g : {&t.f_moments(), &t.h()}) {
    EXPECT_TRUE(g->sparse());
    ASSERT_TRUE(g->shared_length_scales());
    const Eigen::VectorXd mu = g->data_inputs().colwise().mean().transpose();
    const Eigen::MatrixXd Xc = g->data_inputs().rowwise() - mu.transpose();
    const Eigen::MatrixXd S = Eigen::MatrixXd((0.01 * Xc.array().square().colwise().mean().transpose() + 1e-9).matrix().asDiagonal());
    Eigen::VectorXd M1(g->e()), M2(g->e());
    Eigen::MatrixXd V1(g->e(), g->e()), V2 = V1, C1(g->d(), g->e()), C2 = C1;
    filter::MomentWorkspace shared(*g), general(*g);
    general.use_shared_geometry = false;
    ASSERT_TRUE(filter::moments(*g, shared, mu, S, true, M1, V1, C1).ok());
    ASSERT_TRUE(filter::moments(*g, general, mu, S, true, M2, V2, C2).ok());
    // Rounding only: FITC's R = K_mm⁻¹ − A⁻¹ has larger entries than K̃⁻¹ (the ridge 10⁻⁶α² bounds
    // it, not σ_n²), so V's cancellation leaves ~1e-9 relative where the exact model leaves 1e-10.
    EXPECT_TRUE(M1.isApprox(M2, 1e-10));
    EXPECT_TRUE(V1.isApprox(V2, 1e-8)) << "shared\n" << V1 << "\ngeneral\n" << V2;
    EXPECT_TRUE(C1.isApprox(C2, 1e-8));
  }
}
