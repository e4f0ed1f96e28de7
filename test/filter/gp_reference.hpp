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

/// make_gp's data (N points) under the FITC posterior with M seeded inducing inputs spread a
/// little wider than the data (pseudo-inputs, not data points).
inline gp::GpModel make_fitc_gp(int M, int N, int D, int E, std::uint64_t seed, bool shared = false) {
  const gp::GpModel g = make_gp(N, D, E, seed, shared);
  std::mt19937_64 rng(seed + 99);
  return gp::GpModel::fitc(1.1 * randn(M, D, rng), g.inputs(), g.targets(), g.hyper(), g.mean());
}

/// A random PSD, non-diagonal D×D matrix with eigenvalues of order scale².
inline Eigen::MatrixXd random_cov(int D, double scale, std::mt19937_64& rng) {
  const Eigen::MatrixXd A = randn(D, D, rng);
  Eigen::MatrixXd S = scale * scale * (A * A.transpose() / D + 0.2 * Eigen::MatrixXd::Identity(D, D));
  return 0.5 * (S + S.transpose());
}

/// K_a(A, Xs) (rows of A × columns of Xs) of output a of `g`, vectorised.
inline Eigen::MatrixXd gram_cols(const gp::GpModel& g, int a, const Eigen::MatrixXd& A, const Eigen::MatrixXd& Xs) {
  const Eigen::VectorXd il = (-g.hyper().log_ell.row(a).transpose().array()).exp();
  const Eigen::MatrixXd Xa = A * il.asDiagonal();  // rows×D
  const Eigen::MatrixXd Sa = il.asDiagonal() * Xs;  // D×n
  Eigen::MatrixXd K = -2.0 * Xa * Sa;
  K.colwise() += Xa.rowwise().squaredNorm();
  K.rowwise() += Sa.colwise().squaredNorm();
  return (g.signal_var(a) * (-0.5 * K.array().max(0.0)).exp()).matrix();
}

/// Posterior mean (E×n) and latent variance (E×n) of `g` at the columns of Xs (D×n), by the dense
/// formulas (G1)–(G2): k_* explicitly, var = α² − k_*ᵀ K̃⁻¹ k_* (not clamped).
inline void eval_points(const gp::GpModel& g, const Eigen::MatrixXd& Xs, Eigen::MatrixXd& mean,
                        Eigen::MatrixXd& var) {
  const Eigen::Index n = Xs.cols();
  mean.resize(g.e(), n);
  var.resize(g.e(), n);
  for (int a = 0; a < g.e(); ++a) {
    const Eigen::MatrixXd K = gram_cols(g, a, g.inputs(), Xs);
    mean.row(a) = (K.transpose() * g.beta().col(a)).transpose().array() + g.mean()(a);
    const Eigen::MatrixXd iKK = g.inv_gram(a) * K;
    var.row(a) = (g.signal_var(a) - (K.array() * iKK.array()).colwise().sum()).matrix();
  }
}

/// The FITC posterior (gp_model.hpp) at the columns of Xs (D×n) by the N-dimensional dense
/// formulas of Quiñonero-Candela & Rasmussen (2005), independent of the model's β and R:
///   m(x) = m0 + Q_xn (Q_nn + Λ)⁻¹ (y − m0),  var(x) = α² − Q_xn (Q_nn + Λ)⁻¹ Q_nx,
/// with Q_xn = k(x, Z) K_mm⁻¹ K(Z, X), K_mm with the model's reported ridge. Both are
/// evaluated as k(x, Z) w and k(x, Z) G k(Z, x) with w and G formed through the N×N matrix
/// Q_nn + Λ (the model goes through the M×M matrix B instead). Not clamped.
inline void fitc_dense_points(const gp::GpModel& g, const Eigen::MatrixXd& Xs, Eigen::MatrixXd& mean,
                              Eigen::MatrixXd& var) {
  const Eigen::MatrixXd &Z = g.inputs(), &X = g.data_inputs();
  mean.resize(g.e(), Xs.cols());
  var.resize(g.e(), Xs.cols());
  for (int a = 0; a < g.e(); ++a) {
    Eigen::MatrixXd Kmm = gram_cols(g, a, Z, Z.transpose());
    Kmm.diagonal().array() += g.jitter(a);
    const Eigen::MatrixXd Kmn = gram_cols(g, a, Z, X.transpose());
    const Eigen::MatrixXd P = Eigen::LDLT<Eigen::MatrixXd>(Kmm).solve(Kmn);  // K_mm⁻¹ K_mn
    const Eigen::MatrixXd Qnn = Kmn.transpose() * P;
    Eigen::MatrixXd C = Qnn;
    C.diagonal().array() += g.signal_var(a) - Qnn.diagonal().array() + g.noise_var(a);
    const Eigen::LDLT<Eigen::MatrixXd> c(C);
    const Eigen::VectorXd r = g.targets().col(a).array() - g.mean()(a);
    const Eigen::VectorXd w = P * c.solve(r);
    const Eigen::MatrixXd G = P * c.solve(P.transpose());
    const Eigen::MatrixXd Ks = gram_cols(g, a, Z, Xs);  // M×n
    mean.row(a) = (Ks.transpose() * w).transpose().array() + g.mean()(a);
    var.row(a) = (g.signal_var(a) - (Ks.array() * (G * Ks).array()).colwise().sum()).matrix();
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
/// `points(g, Xs, mean, var)` evaluates the posterior (eval_points, or fitc_dense_points for a
/// sparse model).
template <typename PerBatch, typename Points>
inline McMoments mc_moments(const gp::GpModel& g, const Eigen::VectorXd& mu,
                            const Eigen::MatrixXd& Sigma, bool with_noise, int batches,
                            int per_batch, std::uint64_t seed, PerBatch&& per_batch_fn, Points&& points) {
  const int D = g.d(), E = g.e();
  std::mt19937_64 rng(seed);
  const Eigen::MatrixXd L = Sigma.llt().matrixL();
  Eigen::VectorXd sM = Eigen::VectorXd::Zero(E), sM2 = sM;
  Eigen::MatrixXd sV = Eigen::MatrixXd::Zero(E, E), sV2 = sV, sC = Eigen::MatrixXd::Zero(D, E), sC2 = sC;
  Eigen::MatrixXd mean, var;
  for (int b = 0; b < batches; ++b) {
    Eigen::MatrixXd Xs = L * randn(D, per_batch, rng);
    Xs.colwise() += mu;
    points(g, Xs, mean, var);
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

template <typename PerBatch>
inline McMoments mc_moments(const gp::GpModel& g, const Eigen::VectorXd& mu,
                            const Eigen::MatrixXd& Sigma, bool with_noise, int batches,
                            int per_batch, std::uint64_t seed, PerBatch&& per_batch_fn) {
  return mc_moments(g, mu, Sigma, with_noise, batches, per_batch, seed, per_batch_fn,
                    [](const gp::GpModel& m, const Eigen::MatrixXd& Xs, Eigen::MatrixXd& mean,
                       Eigen::MatrixXd& var) { eval_points(m, Xs, mean, var); });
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
