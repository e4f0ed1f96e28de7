// The C API gives the same numbers as the C++ API, bit for bit, for GP moments and filter
// steps on a random model; bad arguments change nothing.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include "tandem/filter/gp_adf.hpp"
#include "tandem/tandem.h"
#include "test_util.hpp"

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

namespace {
struct Gp {
  RowMajor X, Y, log_ell;
  Eigen::VectorXd log_sf, log_sn, mean;
  tandem::gp::GpModel cpp() const {
    return tandem::gp::GpModel(X, Y, {log_ell, log_sf, log_sn}, mean);
  }
  tandem_gp* c() const {
    tandem_gp* g = nullptr;
    EXPECT_EQ(tandem_gp_create(int(X.rows()), int(X.cols()), int(Y.cols()), X.data(), Y.data(), mean.data(),
                               log_ell.data(), log_sf.data(), log_sn.data(), &g),
              TANDEM_OK)
        << tandem_last_error();
    return g;
  }
};
Gp random_gp(int N, int D, int E, std::mt19937_64& rng) {
  Gp g;
  g.X = tandem::test::randn(N, D, rng);
  g.Y = 0.5 * tandem::test::randn(N, E, rng);
  g.log_ell = RowMajor::Constant(E, D, std::log(1.2));
  g.log_sf = Eigen::VectorXd::Constant(E, std::log(0.8));
  g.log_sn = Eigen::VectorXd::Constant(E, std::log(0.1));
  g.mean = Eigen::VectorXd::Constant(E, 0.05);
  return g;
}
}  // namespace

TEST(CApi, FilterStepsEqualTheCppApi) {
  std::mt19937_64 rng(17);
  const Gp f = random_gp(20, 3, 3, rng), h = random_gp(20, 3, 2, rng);
  tandem_gp *cf = f.c(), *ch = h.c();
  tandem_filter* flt = nullptr;
  ASSERT_EQ(tandem_filter_create(cf, ch, 1, &flt), TANDEM_OK) << tandem_last_error();

  const tandem::filter::GpAdfModel model(std::make_shared<const tandem::gp::GpModel>(f.cpp()),
                                         std::make_shared<const tandem::gp::GpModel>(h.cpp()));
  tandem::filter::GpAdfWorkspace ws(model);
  Eigen::VectorXd m = Eigen::VectorXd::Zero(3);
  Eigen::MatrixXd P = 0.1 * Eigen::MatrixXd::Identity(3, 3);
  RowMajor P0 = P;
  ASSERT_EQ(tandem_filter_reset(flt, m.data(), P0.data()), TANDEM_OK);

  const RowMajor Sp = 0.01 * RowMajor::Identity(2, 2);
  for (int k = 0; k < 5; ++k) {
    const Eigen::Vector2d pi(0.1 * k, -0.05 * k);
    ASSERT_TRUE(tandem::filter::step(model, ws, m, P, pi, Eigen::MatrixXd(Sp)).ok());
    Eigen::VectorXd mc(3);
    RowMajor Pc(3, 3);
    ASSERT_EQ(tandem_filter_step(flt, pi.data(), Sp.data(), mc.data(), Pc.data()), TANDEM_OK)
        << tandem_last_error();
    EXPECT_EQ((mc - m).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ((Eigen::MatrixXd(Pc) - P).cwiseAbs().maxCoeff(), 0.0);
  }

  // Moments through the C API equal filter::moments.
  tandem::gp::GpModel hc = h.cpp();
  tandem::filter::MomentWorkspace mws(hc);
  Eigen::VectorXd M(2), Mc(2);
  Eigen::MatrixXd V(2, 2), C(3, 2);
  RowMajor Vc(2, 2), Cc(3, 2);
  const RowMajor S = P;
  ASSERT_TRUE(tandem::filter::moments(hc, mws, m, P, true, M, V, C).ok());
  ASSERT_EQ(tandem_gp_moments(ch, m.data(), S.data(), 1, Mc.data(), Vc.data(), Cc.data()), TANDEM_OK);
  EXPECT_EQ((Mc - M).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((Eigen::MatrixXd(Vc) - V).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_EQ((Eigen::MatrixXd(Cc) - C).cwiseAbs().maxCoeff(), 0.0);

  // Bad arguments: status, message, nothing changed.
  Eigen::VectorXd keep_m = Eigen::VectorXd::Constant(3, 9.0);
  RowMajor keep_P = RowMajor::Constant(3, 3, 9.0);
  const Eigen::Vector2d bad_pi(NAN, 0.0);
  EXPECT_EQ(tandem_filter_step(flt, bad_pi.data(), Sp.data(), keep_m.data(), keep_P.data()),
            TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(keep_m(0), 9.0);
  RowMajor notpsd = -RowMajor::Identity(3, 3);
  EXPECT_EQ(tandem_filter_reset(flt, m.data(), notpsd.data()), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_NE(std::string(tandem_last_error()).find("positive semi-definite"), std::string::npos);
  tandem_filter* wrong = nullptr;
  EXPECT_EQ(tandem_filter_create(ch, cf, 1, &wrong), TANDEM_E_INVALID_ARGUMENT);  // h as f
  EXPECT_EQ(wrong, nullptr);

  tandem_filter_destroy(flt);
  tandem_gp_destroy(cf);
  tandem_gp_destroy(ch);
}
