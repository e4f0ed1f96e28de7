// (K1) and the scalar derivative blocks (D1)–(D4) against analytic values and central finite
// differences (math-spec §13.4).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "tandem/gp/gp_model.hpp"
#include "tandem/gp/se_ard_kernel.hpp"
#include "test_util.hpp"

using namespace tandem::gp;

TEST(SeArdKernel, MatchesClosedFormAndGram) {
  Eigen::Vector3d x(0.1, -0.4, 2.0), xp(0.5, 0.3, 1.0), ell(0.7, 1.3, 2.1);
  const double sf = 1.7;
  const double expect =
      sf * sf * std::exp(-0.5 * (std::pow(0.4 / 0.7, 2) + std::pow(0.7 / 1.3, 2) + std::pow(1.0 / 2.1, 2)));
  EXPECT_NEAR(se_ard(x, xp, ell.array().square().inverse().matrix(), sf * sf), expect, 1e-14);
  Eigen::MatrixXd A(1, 3), B(1, 3);
  A.row(0) = x.transpose();
  B.row(0) = xp.transpose();
  EXPECT_NEAR(se_ard_gram(A, B, ell.array().log().matrix(), std::log(sf))(0, 0), expect, 1e-14);
}

TEST(SeArdKernel, ArdDerivativeFormsMatchFiniteDifferences) {
  // ∂k/∂x' = k Λ⁻¹ (x − x'),  ∂²k/∂x∂x'ᵀ = k [Λ⁻¹ − Λ⁻¹(x−x')(x−x')ᵀΛ⁻¹]   (math-spec §4)
  std::mt19937_64 rng(7);
  const Eigen::VectorXd x = tandem::test::randn(3, 1, rng), xp = tandem::test::randn(3, 1, rng);
  const Eigen::Vector3d ell(0.8, 1.5, 2.5);
  const Eigen::Vector3d il2 = ell.array().square().inverse();
  const double sf2 = 2.0, h = 1e-5;
  const double k = se_ard(x, xp, il2, sf2);
  const Eigen::Vector3d dkdxp = k * il2.asDiagonal() * (x - xp);
  const Eigen::Matrix3d d2 = k * (Eigen::Matrix3d(il2.asDiagonal()) -
                                  il2.asDiagonal() * (x - xp) * (x - xp).transpose() * il2.asDiagonal());
  for (int d = 0; d < 3; ++d) {
    Eigen::VectorXd p = xp, m = xp;
    p(d) += h;
    m(d) -= h;
    const double fd = (se_ard(x, p, il2, sf2) - se_ard(x, m, il2, sf2)) / (2 * h);
    EXPECT_NEAR(fd, dkdxp(d), 1e-6 * std::max(1.0, std::abs(dkdxp(d))));
    for (int c = 0; c < 3; ++c) {
      Eigen::VectorXd xpp = x, xpm = x, xmp = x, xmm = x;
      xpp(c) += h; xmp(c) -= h; xpm(c) += h; xmm(c) -= h;
      Eigen::VectorXd yp = xp, ym = xp;
      yp(d) += h;
      ym(d) -= h;
      const double fdd = (se_ard(xpp, yp, il2, sf2) - se_ard(xpm, ym, il2, sf2) -
                          se_ard(xmp, yp, il2, sf2) + se_ard(xmm, ym, il2, sf2)) / (4 * h * h);
      EXPECT_NEAR(fdd, d2(c, d), 1e-5 * std::max(1.0, std::abs(d2(c, d))));
    }
  }
}

TEST(ScalarSeKernel, DerivativeBlocksMatchFiniteDifferences) {
  const ScalarSeKernel k{0.37, 1.9};
  const double h = 1e-5;
  for (double t : {0.0, 0.2, 0.55}) {
    for (double tp : {0.0, 0.1, 0.45, 0.9}) {
      // (D2) ∂k/∂t', (D3) ∂k/∂t, (D4) ∂²k/∂t∂t'
      const double d2 = (k.ff(t, tp + h) - k.ff(t, tp - h)) / (2 * h);
      const double d3 = (k.ff(t + h, tp) - k.ff(t - h, tp)) / (2 * h);
      const double d4 = (k.ff(t + h, tp + h) - k.ff(t + h, tp - h) - k.ff(t - h, tp + h) +
                         k.ff(t - h, tp - h)) / (4 * h * h);
      EXPECT_NEAR(k.fd(t, tp), d2, 1e-6 * std::max(1.0, std::abs(d2)));
      EXPECT_NEAR(k.df(t, tp), d3, 1e-6 * std::max(1.0, std::abs(d3)));
      EXPECT_NEAR(k.dd(t, tp), d4, 1e-5 * std::max(1.0, std::abs(d4)));
      EXPECT_NEAR(k.df(tp, t), k.fd(t, tp), 1e-15);  // the Gram is symmetric (D5)
    }
  }
  EXPECT_DOUBLE_EQ(k.dd(0.3, 0.3), k.sf2 / (k.ell * k.ell));  // Var f' = σ0²/ℓ²
}
