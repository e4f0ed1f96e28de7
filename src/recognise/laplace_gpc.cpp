#include "tandem/recognise/laplace_gpc.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "tandem/core/error.hpp"
#include "tandem/gp/hyper_optimizer.hpp"

namespace tandem::recognise {
namespace {

constexpr double kPi = 3.14159265358979323846;

inline double expit(double z) {
  if (z >= 0.0) return 1.0 / (1.0 + std::exp(-z));
  const double e = std::exp(z);
  return e / (1.0 + e);
}

// log(1 + e^{-z}) without overflow.
inline double log1pexp_neg(double z) {
  return z > 0.0 ? std::log1p(std::exp(-z)) : -z + std::log1p(std::exp(z));
}

void check_labels(const Eigen::VectorXd& labels, const char* who) {
  for (Eigen::Index i = 0; i < labels.size(); ++i)
    require(labels(i) == 1.0 || labels(i) == -1.0,
            std::string(who) + ": label " + std::to_string(i) + " is not -1 or +1");
}

// Gram with the relative jitter of laplace_gpc.hpp.
Eigen::MatrixXd jittered_gram(const Eigen::MatrixXd& X, const GpcHyper& h) {
  Eigen::MatrixXd K = gpc_gram(X, X, h);
  K.diagonal().array() += kGpcJitter * std::exp(2.0 * h.log_sf);
  return K;
}

// Factor B = I + W^½ K W^½ into L (lower); B's eigenvalues are ≥ 1, so this only fails on NaN.
bool factor_b(const Eigen::MatrixXd& K, const Eigen::VectorXd& sw, Eigen::MatrixXd& L) {
  Eigen::MatrixXd B = sw.asDiagonal() * K * sw.asDiagonal();
  B.diagonal().array() += 1.0;
  Eigen::LLT<Eigen::MatrixXd> llt(B);
  if (llt.info() != Eigen::Success) return false;
  L = llt.matrixL();
  return L.allFinite();
}

}  // namespace

double log_likelihood(const Eigen::VectorXd& labels, const Eigen::VectorXd& phi) {
  double s = 0.0;
  for (Eigen::Index i = 0; i < phi.size(); ++i) s -= log1pexp_neg(labels(i) * phi(i));
  return s;
}

Eigen::MatrixXd gpc_gram(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const GpcHyper& h) {
  const Eigen::ArrayXd inv_ell = (-h.log_ell.array()).exp();
  const Eigen::MatrixXd As = A * inv_ell.matrix().asDiagonal();
  const Eigen::MatrixXd Bs = B * inv_ell.matrix().asDiagonal();
  const double sf2 = std::exp(2.0 * h.log_sf);
  Eigen::MatrixXd K(A.rows(), B.rows());
  for (Eigen::Index j = 0; j < B.rows(); ++j)
    for (Eigen::Index i = 0; i < A.rows(); ++i)
      K(i, j) = sf2 * std::exp(-0.5 * (As.row(i) - Bs.row(j)).squaredNorm());
  return K;
}

LaplaceMode laplace_mode(const Eigen::MatrixXd& K, const Eigen::VectorXd& labels,
                         const NewtonOptions& options) {
  const Eigen::Index N = K.rows();
  require(N > 0 && K.cols() == N && labels.size() == N,
          "Laplace mode: K must be N×N and labels dim N");
  require(K.allFinite(), "Laplace mode: K contains NaN or Inf");
  require(options.max_iterations >= 1 && options.max_halvings >= 0 && options.tolerance > 0.0,
          "Laplace mode: invalid Newton options");
  check_labels(labels, "Laplace mode");
  const Eigen::VectorXd t = (labels.array() + 1.0) * 0.5;

  LaplaceMode m;
  m.phi = Eigen::VectorXd::Zero(N);
  m.a = Eigen::VectorXd::Zero(N);
  m.psi = log_likelihood(labels, m.phi);
  Eigen::VectorXd pi(N), w(N), sw(N), b(N), c(N), a_new(N), phi_new(N);
  for (m.iterations = 0; m.iterations < options.max_iterations;) {
    for (Eigen::Index i = 0; i < N; ++i) {
      pi(i) = expit(m.phi(i));
      w(i) = pi(i) * (1.0 - pi(i));
      sw(i) = std::sqrt(w(i));
    }
    if (!factor_b(K, sw, m.chol_b)) break;
    const auto L = m.chol_b.triangularView<Eigen::Lower>();
    b = w.cwiseProduct(m.phi) + (t - pi);
    c = sw.cwiseProduct(K * b);
    L.solveInPlace(c);
    m.chol_b.transpose().triangularView<Eigen::Upper>().solveInPlace(c);
    a_new = b - sw.cwiseProduct(c);
    phi_new = K * a_new;
    double psi_new = -0.5 * a_new.dot(phi_new) + log_likelihood(labels, phi_new);
    ++m.iterations;
    // Step halving: Newton on the concave Ψ converges, but a full step can overshoot. A
    // decrease at rounding level (near the mode Ψ is flat to ~1e-16 relative) is not one.
    const double slack = 1e-13 * (1.0 + std::abs(m.psi));
    for (int h = 0; !(psi_new >= m.psi - slack) && h < options.max_halvings; ++h) {
      a_new = 0.5 * (m.a + a_new);
      phi_new = 0.5 * (m.phi + phi_new);
      psi_new = -0.5 * a_new.dot(phi_new) + log_likelihood(labels, phi_new);
      ++m.halvings;
    }
    if (!(psi_new >= m.psi - slack)) break;  // no step improves Ψ: not converged
    const double dphi = (phi_new - m.phi).cwiseAbs().maxCoeff();
    m.a = a_new;
    m.phi = phi_new;
    m.psi = psi_new;
    // Newton converges quadratically, so the step size bounds the remaining error by far.
    if (dphi <= options.tolerance * (1.0 + m.phi.cwiseAbs().maxCoeff())) {
      m.converged = true;
      break;
    }
  }
  // Factors at the final φ̂ (C4)–(C5).
  m.grad.resize(N);
  m.w_sqrt.resize(N);
  for (Eigen::Index i = 0; i < N; ++i) {
    const double p = expit(m.phi(i));
    m.grad(i) = t(i) - p;
    m.w_sqrt(i) = std::sqrt(p * (1.0 - p));
  }
  if (!factor_b(K, m.w_sqrt, m.chol_b)) {
    m.converged = false;
    m.log_evidence = -std::numeric_limits<double>::infinity();
    return m;
  }
  m.log_evidence = m.psi - m.chol_b.diagonal().array().log().sum();
  return m;
}

double laplace_log_evidence(const Eigen::MatrixXd& X, const Eigen::VectorXd& labels,
                            const GpcHyper& hyper, Eigen::VectorXd* grad,
                            const NewtonOptions& options) {
  const Eigen::Index N = X.rows(), F = X.cols();
  require(labels.size() == N && hyper.log_ell.size() == F,
          "Laplace evidence: X, labels and log_ell disagree in size");
  if (!hyper.log_ell.allFinite() || !std::isfinite(hyper.log_sf))
    return -std::numeric_limits<double>::infinity();
  const Eigen::MatrixXd K = jittered_gram(X, hyper);
  const LaplaceMode m = laplace_mode(K, labels, options);
  if (!m.converged || !std::isfinite(m.log_evidence))
    return -std::numeric_limits<double>::infinity();
  if (!grad) return m.log_evidence;

  // GPML Alg. 5.1 logic: R = W^½ B⁻¹ W^½, C = L\(W^½ K), diag Σ = diag K − diag CᵀC.
  const auto L = m.chol_b.triangularView<Eigen::Lower>();
  Eigen::MatrixXd LsW = m.w_sqrt.asDiagonal();
  L.solveInPlace(LsW);
  const Eigen::MatrixXd R = LsW.transpose() * LsW;
  Eigen::MatrixXd C = m.w_sqrt.asDiagonal() * K;
  L.solveInPlace(C);
  const Eigen::VectorXd diag_sigma = K.diagonal() - C.colwise().squaredNorm().transpose();
  // s2 = ∂log q/∂φ̂: only −½ log|B| depends on φ̂ (Ψ is stationary there), through W, and
  // ∂log|B|/∂W_ii = Σ_ii, ∂W_ii/∂φ_i = W_ii(1 − 2σ_i), so s2_i = −½ Σ_ii W_ii (1 − 2σ_i).
  Eigen::VectorXd s2(N);
  for (Eigen::Index i = 0; i < N; ++i) {
    const double p = expit(m.phi(i));
    s2(i) = -0.5 * diag_sigma(i) * p * (1.0 - p) * (1.0 - 2.0 * p);
  }
  auto dlogq = [&](const Eigen::MatrixXd& dK) {
    const double s1 = 0.5 * m.a.dot(dK * m.a) - 0.5 * R.cwiseProduct(dK).sum();
    const Eigen::VectorXd bb = dK * m.grad;
    const Eigen::VectorXd s3 = bb - K * (R * bb);
    return s1 + s2.dot(s3);
  };
  grad->resize(F + 1);
  // ∂K/∂log ℓ_d = K ∘ (x_id − x_jd)²/ℓ_d² (the jittered diagonal has r = 0), ∂K/∂log α = 2K.
  Eigen::MatrixXd dK(N, N);
  for (Eigen::Index d = 0; d < F; ++d) {
    const double inv_l2 = std::exp(-2.0 * hyper.log_ell(d));
    for (Eigen::Index j = 0; j < N; ++j)
      for (Eigen::Index i = 0; i < N; ++i) {
        const double r = X(i, d) - X(j, d);
        dK(i, j) = K(i, j) * r * r * inv_l2;
      }
    (*grad)(d) = dlogq(dK);
  }
  (*grad)(F) = dlogq(2.0 * K);
  return m.log_evidence;
}

double logistic_gaussian(double mu, double var, ProbabilityApprox approx) {
  const double v = var > 0.0 ? var : 0.0;
  if (approx == ProbabilityApprox::probit)
    return 0.5 * std::erfc(-mu / std::sqrt(8.0 / kPi + v) / std::sqrt(2.0));
  return expit(mu / std::sqrt(1.0 + kPi * v / 8.0));
}

LaplaceGpc::LaplaceGpc(Eigen::MatrixXd X, Eigen::VectorXd labels, GpcHyper hyper,
                       const NewtonOptions& options)
    : X_(std::move(X)), labels_(std::move(labels)), hyper_(std::move(hyper)) {
  const Eigen::Index N = X_.rows(), F = X_.cols();
  require(N > 0 && F > 0, "GP classifier: empty training set (N and F_c must be > 0)");
  require(labels_.size() == N, "GP classifier: X has " + std::to_string(N) + " rows but " +
                                   std::to_string(labels_.size()) + " labels");
  require(hyper_.log_ell.size() == F,
          "GP classifier: log_ell must have F_c = " + std::to_string(F) + " entries");
  require(X_.allFinite(), "GP classifier: training inputs contain NaN or Inf");
  require(hyper_.log_ell.allFinite() && std::isfinite(hyper_.log_sf),
          "GP classifier: hyper-parameters contain NaN or Inf");
  require((hyper_.log_ell.array().abs() < 50).all() && std::abs(hyper_.log_sf) < 50,
          "GP classifier: log hyper-parameters out of range (|log| must be < 50)");
  check_labels(labels_, "GP classifier");
  mode_ = laplace_mode(jittered_gram(X_, hyper_), labels_, options);
  require(mode_.converged && mode_.phi.allFinite(),
          "GP classifier: the Newton iteration for the posterior mode did not converge");
  inv_ell2_ = (-2.0 * hyper_.log_ell.array()).exp().matrix();
  sf2_ = std::exp(2.0 * hyper_.log_sf);
}

void LaplaceGpc::predict_latent(const Eigen::Ref<const Eigen::VectorXd>& x, GpcWorkspace& ws,
                                double& mu, double& var) const {
  const Eigen::Index N = X_.rows(), F = X_.cols();
  for (Eigen::Index i = 0; i < N; ++i) {
    double q = 0.0;
    for (Eigen::Index d = 0; d < F; ++d) {
      const double r = x(d) - X_(i, d);
      q += r * r * inv_ell2_(d);
    }
    ws.kstar(i) = sf2_ * std::exp(-0.5 * q);
  }
  mu = ws.kstar.head(N).dot(mode_.grad);
  ws.v.head(N) = mode_.w_sqrt.cwiseProduct(ws.kstar.head(N));
  mode_.chol_b.triangularView<Eigen::Lower>().solveInPlace(ws.v.head(N));
  var = std::max(0.0, sf2_ - ws.v.head(N).squaredNorm());
}

double LaplaceGpc::probability(const Eigen::Ref<const Eigen::VectorXd>& x, GpcWorkspace& ws,
                               ProbabilityApprox approx) const {
  if (!x.allFinite()) return std::numeric_limits<double>::quiet_NaN();
  double mu = 0.0, var = 0.0;
  predict_latent(x, ws, mu, var);
  return logistic_gaussian(mu, var, approx);
}

LaplaceGpc train_gpc(const Eigen::MatrixXd& X, const Eigen::VectorXd& labels,
                     const Eigen::VectorXi& groups_in, const GpcTrainOptions& options,
                     GpcTrainReport* report) {
  const Eigen::Index N = X.rows(), F = X.cols();
  require(N >= 2 && F > 0, "GP classifier training: need at least 2 points and F_c > 0");
  require(labels.size() == N, "GP classifier training: X has " + std::to_string(N) +
                                  " rows but " + std::to_string(labels.size()) + " labels");
  require(X.allFinite(), "GP classifier training: inputs contain NaN or Inf");
  check_labels(labels, "GP classifier training");
  require((labels.array() > 0).any() && (labels.array() < 0).any(),
          "GP classifier training: both classes (+1 and -1) need at least one example");
  require(options.restarts >= 1 && options.max_iterations >= 1 && options.ell_ratio_max > 1.0 &&
              options.sf_min > 0.0 && options.sf_max > options.sf_min &&
              options.curb_power >= 2 && options.curb_power % 2 == 0,
          "GP classifier training: invalid options");
  Eigen::VectorXi groups = groups_in;
  if (groups.size() == 0) {
    groups.resize(F);
    for (Eigen::Index d = 0; d < F; ++d) groups(d) = static_cast<int>(d);
  }
  require(groups.size() == F && groups.minCoeff() == 0,
          "GP classifier training: groups must have F_c entries numbered from 0");
  const int G = groups.maxCoeff() + 1;
  for (int g = 0; g < G; ++g)
    require((groups.array() == g).any(), "GP classifier training: group " + std::to_string(g) +
                                             " has no feature");

  // Spread of each group: the pooled within-column standard deviation of its features.
  Eigen::VectorXd log_spread(G);
  for (int g = 0; g < G; ++g) {
    double ss = 0.0;
    int cols = 0;
    for (Eigen::Index d = 0; d < F; ++d) {
      if (groups(d) != g) continue;
      ss += (X.col(d).array() - X.col(d).mean()).square().sum() / static_cast<double>(N - 1 > 0 ? N - 1 : 1);
      ++cols;
    }
    const double s = std::sqrt(ss / cols);
    log_spread(g) = std::log(s > 1e-12 ? s : 1.0);
  }
  const double w_ell = std::log(options.ell_ratio_max);
  const double c_sf = 0.5 * (std::log(options.sf_min) + std::log(options.sf_max));
  const double w_sf = 0.5 * (std::log(options.sf_max) - std::log(options.sf_min));
  const int p = options.curb_power;
  auto expand = [&](const Eigen::VectorXd& th) {
    GpcHyper h;
    h.log_ell.resize(F);
    for (Eigen::Index d = 0; d < F; ++d) h.log_ell(d) = th(groups(d));
    h.log_sf = th(G);
    return h;
  };
  auto objective = [&](const Eigen::VectorXd& th, Eigen::VectorXd& g) -> double {
    Eigen::VectorXd gf;
    const double lq = laplace_log_evidence(X, labels, expand(th), &gf);
    if (!std::isfinite(lq)) return std::numeric_limits<double>::infinity();
    g.setZero(G + 1);
    for (Eigen::Index d = 0; d < F; ++d) g(groups(d)) -= gf(d);
    g(G) = -gf(F);
    double v = -lq, dv = 0.0;
    for (int k = 0; k < G; ++k) {
      v += gp::curb_penalty(th(k), log_spread(k), w_ell, p, &dv);
      g(k) += dv;
    }
    v += gp::curb_penalty(th(G), c_sf, w_sf, p, &dv);
    g(G) += dv;
    return v;
  };
  std::vector<Eigen::VectorXd> starts;
  const double ell_factor[] = {1.0, 3.0, 0.3};
  const double sf_start[] = {2.0, 3.0, 1.0};
  for (int r = 0; r < options.restarts; ++r) {
    Eigen::VectorXd th(G + 1);
    th.head(G) = log_spread.array() + std::log(ell_factor[r % 3]);
    th(G) = std::log(sf_start[r % 3]);
    starts.push_back(th);
  }
  gp::MinimizeOptions mo;
  mo.max_iterations = options.max_iterations;
  const gp::MinimizeResult res = gp::minimize_lbfgs(objective, starts, mo);
  require(res.ok, "GP classifier training: no finite Laplace evidence at any start");
  LaplaceGpc gpc(X, labels, expand(res.x));
  if (report) {
    report->log_evidence = gpc.mode().log_evidence;
    report->iterations = res.iterations;
    report->evaluations = res.evaluations;
  }
  return gpc;
}

}  // namespace tandem::recognise
