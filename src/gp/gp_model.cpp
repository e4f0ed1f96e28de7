#include "tandem/gp/gp_model.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "tandem/core/error.hpp"
#include "tandem/gp/jitter_cholesky.hpp"

namespace tandem::gp {

Eigen::MatrixXd se_ard_gram(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                            const Eigen::VectorXd& log_ell, double log_sf) {
  const Eigen::ArrayXd inv_ell = (-log_ell.array()).exp();
  // Scale the inputs once, then exponentiate the squared distances (all exponents ≤ 0).
  const Eigen::MatrixXd As = A * inv_ell.matrix().asDiagonal();
  const Eigen::MatrixXd Bs = B * inv_ell.matrix().asDiagonal();
  Eigen::MatrixXd K(A.rows(), B.rows());
  const double sf2 = std::exp(2.0 * log_sf);
  for (Eigen::Index j = 0; j < B.rows(); ++j)
    for (Eigen::Index i = 0; i < A.rows(); ++i)
      K(i, j) = sf2 * std::exp(-0.5 * (As.row(i) - Bs.row(j)).squaredNorm());
  return K;
}

GpModel::GpModel(Eigen::MatrixXd X, Eigen::MatrixXd Y, GpHyper hyper, Eigen::VectorXd mean)
    : X_(std::move(X)), Y_(std::move(Y)), hyper_(std::move(hyper)), mean_(std::move(mean)) {
  const Eigen::Index N = X_.rows(), D = X_.cols(), E = Y_.cols();
  require(N > 0 && D > 0 && E > 0, "GP: empty training set (N, D and E must be > 0)");
  require(Y_.rows() == N, "GP: X has " + std::to_string(N) + " rows but Y has " +
                              std::to_string(Y_.rows()));
  require(hyper_.log_ell.rows() == E && hyper_.log_ell.cols() == D,
          "GP: log_ell must be E×D = " + std::to_string(E) + "×" + std::to_string(D));
  require(hyper_.log_sf.size() == E && hyper_.log_sn.size() == E,
          "GP: log_sf and log_sn must have E = " + std::to_string(E) + " entries");
  require(mean_.size() == E, "GP: mean must have E = " + std::to_string(E) + " entries");
  require(X_.allFinite() && Y_.allFinite(), "GP: training data contain NaN or Inf");
  require(hyper_.log_ell.allFinite() && hyper_.log_sf.allFinite() && hyper_.log_sn.allFinite() &&
              mean_.allFinite(),
          "GP: hyper-parameters or mean contain NaN or Inf");
  require((hyper_.log_ell.array().abs() < 300).all() && (hyper_.log_sf.array().abs() < 300).all() &&
              (hyper_.log_sn.array().abs() < 300).all(),
          "GP: log hyper-parameters out of range (|log| must be < 300)");

  beta_.resize(N, E);
  jitter_.resize(E);
  inv_gram_.resize(static_cast<size_t>(E));
  chol_.resize(static_cast<size_t>(E));
  shared_ell_ = true;
  for (Eigen::Index a = 0; a < E; ++a) {
    if (a > 0 && hyper_.log_ell.row(a) != hyper_.log_ell.row(0)) shared_ell_ = false;
    Eigen::MatrixXd Kt = se_ard_gram(X_, X_, hyper_.log_ell.row(a).transpose(), hyper_.log_sf(a));
    Kt.diagonal().array() += std::exp(2.0 * hyper_.log_sn(a));
    JitterCholesky fac = jitter_cholesky(Kt);
    require(fac.ok, "GP: the noisy Gram matrix of output " + std::to_string(a) +
                        " is not positive definite even with jitter");
    jitter_(a) = fac.jitter;
    beta_.col(a) = fac.llt.solve((Y_.col(a).array() - mean_(a)).matrix());
    inv_gram_[static_cast<size_t>(a)] = fac.llt.solve(Eigen::MatrixXd::Identity(N, N));
    chol_[static_cast<size_t>(a)] = fac.llt.matrixL();
  }
}

double GpModel::signal_var(int a) const { return std::exp(2.0 * hyper_.log_sf(a)); }
double GpModel::noise_var(int a) const { return std::exp(2.0 * hyper_.log_sn(a)); }

void GpModel::predict(const Eigen::Ref<const Eigen::VectorXd>& x,
                      Eigen::Ref<Eigen::VectorXd> mean_out,
                      Eigen::Ref<Eigen::VectorXd> var_out) const {
  require(x.size() == d(), "GP predict: input must have D = " + std::to_string(d()) + " entries");
  require(mean_out.size() == e() && var_out.size() == e(),
          "GP predict: outputs must have E = " + std::to_string(e()) + " entries");
  require(x.allFinite(), "GP predict: input contains NaN or Inf");
  for (int a = 0; a < e(); ++a) {
    const Eigen::VectorXd ks =
        se_ard_gram(X_, x.transpose(), hyper_.log_ell.row(a).transpose(), hyper_.log_sf(a));
    mean_out(a) = mean_(a) + ks.dot(beta_.col(a));
    const Eigen::VectorXd v = chol_[static_cast<size_t>(a)].triangularView<Eigen::Lower>().solve(ks);
    var_out(a) = std::max(0.0, signal_var(a) - v.squaredNorm());
  }
}

}  // namespace tandem::gp
