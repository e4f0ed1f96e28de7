#pragma once
// Independent references for the filter tests (math-spec §13.1–§13.2): small seeded GP models,
// batched evaluation of the posterior mean/variance at many points with dense formulas, Monte
// Carlo moments with batch-means standard errors, and Gauss–Hermite nodes (Golub–Welsch).
#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "tandem/gp/gp_model.hpp"
#include "test_util.hpp"

namespace tandem::test {

/// A GP with N seeded random inputs (N×D), smooth targets plus noise, fixed hyper-parameters.
/// `shared` gives every output the same length-scales. `offset` is added to Y and to m0.
inline gp::GpModel make_gp(int N, int D, int E, std::uint64_t seed, bool shared = false,
                           double offset = 0.0, double ell_scale = 1.0) {
  std::mt19937_64 rng(seed);
  Eigen::MatrixXd X = randn(N, D, rng);
  const Eigen::MatrixXd Wt = randn(D, E, rng);
  const Eigen::MatrixXd noise = randn(N, E, rng);
  Eigen::MatrixXd Y = ((X * Wt).array().sin() + 0.05 * noise.array()).matrix();
  gp::GpHyper h;
  h.log_ell.resize(E, D);
  h.log_sf.resize(E);
  h.log_sn.resize(E);
  Eigen::VectorXd m0(E);
  for (int a = 0; a < E; ++a) {
    for (int d = 0; d < D; ++d)
      h.log_ell(a, d) = std::log(ell_scale * (0.9 + 0.15 * d + (shared ? 0.0 : 0.35 * a)));
    h.log_sf(a) = std::log(0.8 + 0.3 * a);
    h.log_sn(a) = std::log(0.05 + 0.03 * a);
    m0(a) = 0.1 * a - 0.05;
  }
  Y.array() += offset;
  m0.array() += offset;
  return gp::GpModel(std::move(X), std::move(Y), std::move(h), std::move(m0));
}

/// A random PSD, non-diagonal D×D matrix with eigenvalues of order scale².
inline Eigen::MatrixXd random_cov(int D, double scale, std::mt19937_64& rng) {
  const Eigen::MatrixXd A = randn(D, D, rng);
  Eigen::MatrixXd S = scale * scale * (A * A.transpose() / D + 0.2 * Eigen::MatrixXd::Identity(D, D));
  return 0.5 * (S + S.transpose());
}

/// Posterior mean (E×n) and latent variance (E×n) of `g` at the columns of Xs (D×n), by the dense
/// formulas (G1)–(G2): k_* explicitly, var = α² − k_*ᵀ K̃⁻¹ k_* (not clamped).
inline void eval_points(const gp::GpModel& g, const Eigen::MatrixXd& Xs, Eigen::MatrixXd& mean,
                        Eigen::MatrixXd& var) {
  const Eigen::Index n = Xs.cols();
  mean.resize(g.e(), n);
  var.resize(g.e(), n);
  for (int a = 0; a < g.e(); ++a) {
    const Eigen::VectorXd il = (-g.hyper().log_ell.row(a).transpose().array()).exp();
    const Eigen::MatrixXd Xa = g.inputs() * il.asDiagonal();  // N×D
    const Eigen::MatrixXd Sa = il.asDiagonal() * Xs;          // D×n
    Eigen::MatrixXd K = -2.0 * Xa * Sa;
    K.colwise() += Xa.rowwise().squaredNorm();
    K.rowwise() += Sa.colwise().squaredNorm();
    K = (g.signal_var(a) * (-0.5 * K.array().max(0.0)).exp()).matrix();
    mean.row(a) = (K.transpose() * g.beta().col(a)).transpose().array() + g.mean()(a);
    const Eigen::MatrixXd iKK = g.inv_gram(a) * K;
    var.row(a) = (g.signal_var(a) - (K.array() * iKK.array()).colwise().sum()).matrix();
  }
}

/// Rao-Blackwellised moments (§13.1): M = E[m(x)], V = Cov[m(x)] + diag E[var(x)] (+σ_n²),
/// C = Cov[x, m(x)], from `batches` × `per_batch` samples x ~ N(mu, Sigma). Each batch gives an
/// unbiased estimate; the result is their average and `se_*` the batch-means standard error.
struct McMoments {
  Eigen::VectorXd M, se_M;
  Eigen::MatrixXd V, se_V, C, se_C;
};

/// Per-batch estimates (for derived quantities): called as f(M_b, V_b, C_b) for each batch.
template <typename PerBatch>
inline McMoments mc_moments(const gp::GpModel& g, const Eigen::VectorXd& mu,
                            const Eigen::MatrixXd& Sigma, bool with_noise, int batches,
                            int per_batch, std::uint64_t seed, PerBatch&& per_batch_fn) {
  const int D = g.d(), E = g.e();
  std::mt19937_64 rng(seed);
  const Eigen::MatrixXd L = Sigma.llt().matrixL();
  Eigen::VectorXd sM = Eigen::VectorXd::Zero(E), sM2 = sM;
  Eigen::MatrixXd sV = Eigen::MatrixXd::Zero(E, E), sV2 = sV, sC = Eigen::MatrixXd::Zero(D, E), sC2 = sC;
  Eigen::MatrixXd mean, var;
  for (int b = 0; b < batches; ++b) {
    Eigen::MatrixXd Xs = L * randn(D, per_batch, rng);
    Xs.colwise() += mu;
    eval_points(g, Xs, mean, var);
    const Eigen::VectorXd Mb = mean.rowwise().mean();
    const Eigen::VectorXd xb = Xs.rowwise().mean();
    const Eigen::MatrixXd mc = mean.colwise() - Mb;
    const Eigen::MatrixXd xc = Xs.colwise() - xb;
    Eigen::MatrixXd Vb = mc * mc.transpose() / (per_batch - 1.0);
    Vb.diagonal() += var.rowwise().mean();
    if (with_noise)
      for (int a = 0; a < E; ++a) Vb(a, a) += g.noise_var(a);
    const Eigen::MatrixXd Cb = xc * mc.transpose() / (per_batch - 1.0);
    per_batch_fn(Mb, Vb, Cb);
    sM += Mb;
    sM2 += Mb.cwiseAbs2();
    sV += Vb;
    sV2 += Vb.cwiseAbs2();
    sC += Cb;
    sC2 += Cb.cwiseAbs2();
  }
  const double B = batches;
  auto se = [B](const auto& s, const auto& s2) {
    return ((s2.array() / B - (s.array() / B).square()).max(0.0) * B / (B - 1.0) / B).sqrt().matrix().eval();
  };
  McMoments r;
  r.M = sM / B;
  r.V = sV / B;
  r.C = sC / B;
  r.se_M = se(sM, sM2);
  r.se_V = se(sV, sV2);
  r.se_C = se(sC, sC2);
  return r;
}

inline McMoments mc_moments(const gp::GpModel& g, const Eigen::VectorXd& mu,
                            const Eigen::MatrixXd& Sigma, bool with_noise, int batches,
                            int per_batch, std::uint64_t seed) {
  return mc_moments(g, mu, Sigma, with_noise, batches, per_batch, seed,
                    [](const Eigen::VectorXd&, const Eigen::MatrixXd&, const Eigen::MatrixXd&) {});
}

/// Probabilists' Gauss–Hermite rule (weight N(0,1)) with n nodes, by Golub–Welsch.
inline void gauss_hermite(int n, Eigen::VectorXd& nodes, Eigen::VectorXd& weights) {
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(n, n);
  for (int k = 1; k < n; ++k) J(k, k - 1) = J(k - 1, k) = std::sqrt(static_cast<double>(k));
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(J);
  nodes = es.eigenvalues();
  weights = es.eigenvectors().row(0).transpose().cwiseAbs2();
  weights /= weights.sum();
}

}  // namespace tandem::test
