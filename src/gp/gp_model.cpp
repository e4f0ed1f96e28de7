#include "tandem/gp/gp_model.hpp"

#include <Eigen/Cholesky>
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

namespace {
constexpr Eigen::Index kFitcBlock = 2048;  // data rows per block of build_fitc()

bool same_length_scales(const GpHyper& h) {
  for (Eigen::Index a = 1; a < h.log_ell.rows(); ++a)
    if (h.log_ell.row(a) != h.log_ell.row(0)) return false;
  return true;
}
}  // namespace

GpModel::GpModel(Eigen::MatrixXd X, Eigen::MatrixXd Y, GpHyper hyper, Eigen::VectorXd mean)
    : X_(std::move(X)), Y_(std::move(Y)), hyper_(std::move(hyper)), mean_(std::move(mean)) {
  check_inputs();
  build_exact();
}

GpModel GpModel::fitc(Eigen::MatrixXd Z, Eigen::MatrixXd X, Eigen::MatrixXd Y, GpHyper hyper,
                      Eigen::VectorXd mean) {
  GpModel g;
  g.posterior_ = GpPosterior::fitc;
  g.X_ = std::move(Z);
  g.data_X_ = std::move(X);
  g.Y_ = std::move(Y);
  g.hyper_ = std::move(hyper);
  g.mean_ = std::move(mean);
  g.check_inputs();
  g.build_fitc();
  return g;
}

GpModel GpModel::with_hyper(GpHyper hyper) const {
  if (sparse()) return fitc(X_, data_X_, Y_, std::move(hyper), mean_);
  return GpModel(X_, Y_, std::move(hyper), mean_);
}

GpModel GpModel::outputs(const std::vector<int>& which) const {
  // Each output's β, R, L and jitter depend on that output alone: the selected ones are copied,
  // not computed again (an O(M²N) FITC or O(N³) exact build per output at every model load).
  const auto E = static_cast<Eigen::Index>(which.size());
  require(E > 0, "GP: select at least one output");
  GpModel g;
  g.posterior_ = posterior_;
  g.X_ = X_;
  g.data_X_ = data_X_;
  g.hyper_ = GpHyper{Eigen::MatrixXd(E, d()), Eigen::VectorXd(E), Eigen::VectorXd(E)};
  g.Y_.resize(Y_.rows(), E);
  g.mean_.resize(E);
  g.beta_.resize(beta_.rows(), E);
  g.jitter_.resize(E);
  for (Eigen::Index i = 0; i < E; ++i) {
    const int a = which[static_cast<size_t>(i)];
    require(a >= 0 && a < e(), "GP: output " + std::to_string(a) + " out of range [0, " + std::to_string(e()) + ")");
    g.hyper_.log_ell.row(i) = hyper_.log_ell.row(a);
    g.hyper_.log_sf(i) = hyper_.log_sf(a);
    g.hyper_.log_sn(i) = hyper_.log_sn(a);
    g.Y_.col(i) = Y_.col(a);
    g.mean_(i) = mean_(a);
    g.beta_.col(i) = beta_.col(a);
    g.jitter_(i) = jitter_(a);
    g.inv_gram_.push_back(inv_gram_[static_cast<size_t>(a)]);
    g.chol_.push_back(chol_[static_cast<size_t>(a)]);
  }
  g.shared_ell_ = same_length_scales(g.hyper_);
  return g;
}

void GpModel::check_inputs() const {
  const Eigen::MatrixXd& Xd = data_inputs();
  const Eigen::Index N = Xd.rows(), D = Xd.cols(), E = Y_.cols();
  require(N > 0 && D > 0 && E > 0, "GP: empty training set (N, D and E must be > 0)");
  require(Y_.rows() == N, "GP: X has " + std::to_string(N) + " rows but Y has " +
                              std::to_string(Y_.rows()));
  if (sparse()) {
    require(X_.rows() >= 1 && X_.rows() <= N && X_.cols() == D,
            "GP (FITC): the inducing inputs must be M×D with 1 <= M <= N = " + std::to_string(N) +
                " and D = " + std::to_string(D) + " (got " + std::to_string(X_.rows()) + "×" +
                std::to_string(X_.cols()) + ")");
    require(X_.allFinite(), "GP (FITC): inducing inputs contain NaN or Inf");
  }
  require(hyper_.log_ell.rows() == E && hyper_.log_ell.cols() == D,
          "GP: log_ell must be E×D = " + std::to_string(E) + "×" + std::to_string(D));
  require(hyper_.log_sf.size() == E && hyper_.log_sn.size() == E,
          "GP: log_sf and log_sn must have E = " + std::to_string(E) + " entries");
  require(mean_.size() == E, "GP: mean must have E = " + std::to_string(E) + " entries");
  require(Xd.allFinite() && Y_.allFinite(), "GP: training data contain NaN or Inf");
  require(hyper_.log_ell.allFinite() && hyper_.log_sf.allFinite() && hyper_.log_sn.allFinite() &&
              mean_.allFinite(),
          "GP: hyper-parameters or mean contain NaN or Inf");
  require((hyper_.log_ell.array().abs() < 300).all() && (hyper_.log_sf.array().abs() < 300).all() &&
              (hyper_.log_sn.array().abs() < 300).all(),
          "GP: log hyper-parameters out of range (|log| must be < 300)");
}


void GpModel::size_caches() {
  const Eigen::Index E = Y_.cols();
  beta_.resize(X_.rows(), E);
  jitter_.resize(E);
  inv_gram_.resize(static_cast<size_t>(E));
  chol_.resize(static_cast<size_t>(E));
  shared_ell_ = same_length_scales(hyper_);
}

void GpModel::build_exact() {
  const Eigen::Index N = X_.rows(), E = Y_.cols();
  size_caches();
  for (Eigen::Index a = 0; a < E; ++a) {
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

void GpModel::build_fitc() {
  const Eigen::Index M = X_.rows(), E = Y_.cols();
  size_caches();
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(M, M);
  for (Eigen::Index a = 0; a < E; ++a) {
    const auto sa = static_cast<size_t>(a);
    const Eigen::VectorXd ell = hyper_.log_ell.row(a).transpose();
    const double sf2 = signal_var(static_cast<int>(a)), sn2 = noise_var(static_cast<int>(a));
    Eigen::MatrixXd Kmm = se_ard_gram(X_, X_, ell, hyper_.log_sf(a));
    Kmm.diagonal().array() += kFitcRidge * sf2;
    JitterCholesky fac = jitter_cholesky(Kmm);
    require(fac.ok, "GP (FITC): the inducing Gram matrix of output " + std::to_string(a) +
                        " is not positive definite even with jitter");
    jitter_(a) = kFitcRidge * sf2 + fac.jitter;
    const Eigen::MatrixXd Lm = fac.llt.matrixL();
    const auto L = Lm.triangularView<Eigen::Lower>();
    // B = I + V Λ⁻¹ Vᵀ and w = V Λ⁻¹ r, V = L_m⁻¹ K_mn, accumulated over blocks of the data so
    // that memory is O(M·block) whatever N (a pool of 10⁵ rows would otherwise hold M×N matrices).
    // Λ = diag(K_nn − Q_nn) + σ_n²: K_nn's diagonal is α², Q_nn's V's columns' squared norms.
    Eigen::MatrixXd B = I;
    Eigen::VectorXd w = Eigen::VectorXd::Zero(M);
    const Eigen::Index N = data_X_.rows();
    for (Eigen::Index j0 = 0; j0 < N; j0 += kFitcBlock) {
      const Eigen::Index nb = std::min(kFitcBlock, N - j0);
      const Eigen::MatrixXd V = L.solve(se_ard_gram(X_, data_X_.middleRows(j0, nb), ell, hyper_.log_sf(a)));
      const Eigen::ArrayXd lam = (sf2 - V.colwise().squaredNorm().transpose().array()).max(0.0) + sn2;
      B.selfadjointView<Eigen::Lower>().rankUpdate(V * lam.rsqrt().matrix().asDiagonal());
      w.noalias() += V * ((Y_.col(a).segment(j0, nb).array() - mean_(a)) / lam).matrix();
    }
    B.triangularView<Eigen::StrictlyUpper>() = B.transpose();
    const Eigen::LLT<Eigen::MatrixXd> lb(B);
    require(lb.info() == Eigen::Success, "GP (FITC): B = I + V Λ⁻¹ Vᵀ of output " + std::to_string(a) +
                                             " could not be factored");
    beta_.col(a) = L.transpose().solve(lb.solve(w));
    // R = L_m⁻ᵀ (I − B⁻¹) L_m⁻¹, symmetric by construction; rounding made exactly so.
    const Eigen::MatrixXd P = L.transpose().solve(I - lb.solve(I));  // L_m⁻ᵀ T
    Eigen::MatrixXd R = L.transpose().solve(P.transpose());          // L_m⁻ᵀ (L_m⁻ᵀ T)ᵀ = L_m⁻ᵀ T L_m⁻¹
    inv_gram_[sa] = 0.5 * (R + R.transpose());
    chol_[sa] = Lm;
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
    if (sparse()) {  // α² − kᵀ R k (R is not the inverse of a Gram matrix)
      var_out(a) = std::max(0.0, signal_var(a) - ks.dot(inv_gram_[static_cast<size_t>(a)] * ks));
      continue;
    }
    const Eigen::VectorXd v = chol_[static_cast<size_t>(a)].triangularView<Eigen::Lower>().solve(ks);
    var_out(a) = std::max(0.0, signal_var(a) - v.squaredNorm());
  }
}

}  // namespace tandem::gp
