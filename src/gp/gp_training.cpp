#include "tandem/gp/gp_training.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "tandem/core/error.hpp"
#include "tandem/gp/hyper_optimizer.hpp"
#include "tandem/gp/jitter_cholesky.hpp"

namespace tandem::gp {
namespace {

constexpr double kLog2Pi = 1.8378770664093454836;

Eigen::VectorXd column_std(const Eigen::MatrixXd& A) {
  const Eigen::RowVectorXd m = A.colwise().mean();
  Eigen::VectorXd s = ((A.rowwise() - m).array().square().colwise().sum() /
                       std::max<double>(1.0, static_cast<double>(A.rows() - 1)))
                          .sqrt()
                          .transpose();
  for (Eigen::Index i = 0; i < s.size(); ++i)
    if (!(s(i) > 1e-12)) s(i) = 1.0;  // a constant column: any length-scale, pick 1
  return s;
}

}  // namespace

double gram_nlml(const Eigen::MatrixXd& Kt, const Eigen::VectorXd& y, Eigen::MatrixXd* W) {
  JitterCholesky fac = jitter_cholesky(Kt);
  if (!fac.ok) return std::numeric_limits<double>::infinity();
  const Eigen::VectorXd beta = fac.llt.solve(y);
  if (W) {
    *W = fac.llt.solve(Eigen::MatrixXd::Identity(Kt.rows(), Kt.cols()));
    *W = beta * beta.transpose() - *W;
  }
  return 0.5 * y.dot(beta) + 0.5 * fac.log_det() + 0.5 * static_cast<double>(y.size()) * kLog2Pi;
}

double se_ard_nlml(const Eigen::MatrixXd& X, const Eigen::VectorXd& y,
                   const Eigen::VectorXd& log_ell, double log_sf, double log_sn,
                   Eigen::VectorXd* grad) {
  const Eigen::Index N = X.rows(), D = X.cols();
  const Eigen::MatrixXd K = se_ard_gram(X, X, log_ell, log_sf);
  Eigen::MatrixXd Kt = K;
  const double sn2 = std::exp(2.0 * log_sn);
  Kt.diagonal().array() += sn2;
  Eigen::MatrixXd W;
  const double nlml = gram_nlml(Kt, y, grad ? &W : nullptr);
  if (grad && std::isfinite(nlml)) {
    grad->resize(D + 2);
    // ∂K̃/∂log ℓ_d = K ∘ (x_id − x_jd)²/ℓ_d², ∂K̃/∂log α = 2K, ∂K̃/∂log σ_n = 2σ_n² I.
    const Eigen::MatrixXd WK = W.cwiseProduct(K);
    const Eigen::ArrayXd inv_ell2 = (-2.0 * log_ell.array()).exp();
    for (Eigen::Index d = 0; d < D; ++d) {
      double g = 0.0;
      for (Eigen::Index j = 0; j < N; ++j)
        for (Eigen::Index i = 0; i < N; ++i) {
          const double r = X(i, d) - X(j, d);
          g += WK(i, j) * r * r;
        }
      (*grad)(d) = -0.5 * g * inv_ell2(d);
    }
    (*grad)(D) = -WK.sum();
    (*grad)(D + 1) = -sn2 * W.diagonal().sum();
  }
  return nlml;
}

GpModel train_gp(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y, const GpTrainOptions& options,
                 GpTrainReport* report) {
  const Eigen::Index N = X.rows(), D = X.cols(), E = Y.cols();
  require(N >= 2 && D > 0 && E > 0, "GP training: need at least 2 points, D > 0 and E > 0");
  require(Y.rows() == N, "GP training: X has " + std::to_string(N) + " rows but Y has " +
                             std::to_string(Y.rows()));
  require(X.allFinite() && Y.allFinite(), "GP training: data contain NaN or Inf");
  require(options.restarts >= 1 && options.max_iterations >= 1 && options.snr_max > 1.0 &&
              options.ell_ratio_max > 1.0 && options.curb_power >= 2 && options.curb_power % 2 == 0,
          "GP training: invalid options (restarts, max_iterations >= 1; snr_max, ell_ratio_max > 1; "
          "curb_power even and >= 2)");

  const Eigen::VectorXd sx = column_std(X);
  const Eigen::VectorXd log_sx = sx.array().log().matrix();
  const double w_ell = std::log(options.ell_ratio_max), w_snr = std::log(options.snr_max);
  const int p = options.curb_power;
  std::vector<char> ignored(static_cast<size_t>(D), 0);
  for (const int d : options.ignored_inputs) {
    require(d >= 0 && d < D, "GP training: ignored input " + std::to_string(d) + " is not in [0, " +
                                 std::to_string(D) + ")");
    ignored[static_cast<size_t>(d)] = 1;
  }
  require(options.ignored_inputs.empty() || options.ignored_ell_ratio > 1.0,
          "GP training: ignored_ell_ratio must be > 1");
  require(options.ell_floor.empty() || options.ell_floor.size() == static_cast<size_t>(D),
          "GP training: ell_floor must be empty or have one value per input");
  Eigen::VectorXd log_floor = Eigen::VectorXd::Constant(D, -std::numeric_limits<double>::infinity());
  for (size_t d = 0; d < options.ell_floor.size(); ++d) {
    const double v = options.ell_floor[d];
    require(std::isfinite(v) && v >= 0, "GP training: ell_floor values must be finite and >= 0");
    if (v > 0) log_floor(static_cast<Eigen::Index>(d)) = std::log(v);
  }
  constexpr double kFloorWidth = 0.05;
  // Flat along an ignored input: ratio × its spread, and never below ratio × its magnitude or
  // ratio × 1 (a nearly constant column must not get a length-scale as small as its spread).
  Eigen::VectorXd log_flat(D);
  for (Eigen::Index d = 0; d < D; ++d) {
    const double mag = X.col(d).cwiseAbs().maxCoeff();
    log_flat(d) = std::log(options.ignored_ell_ratio) + std::log(std::max({sx(d), mag, 1.0}));
  }

  GpHyper hyper{Eigen::MatrixXd(E, D), Eigen::VectorXd(E), Eigen::VectorXd(E)};
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(E);
  if (report) *report = GpTrainReport{};

  // The curbs and the floor on log ℓ (added to v, their derivatives to g.head(D)).
  auto ell_penalty = [&](const Eigen::VectorXd& th, Eigen::VectorXd& g) -> double {
    double v = 0.0, dv = 0.0;
    for (Eigen::Index d = 0; d < D; ++d) {
      if (ignored[static_cast<size_t>(d)]) {
        g(d) = 0.0;  // held at its start: L-BFGS never moves a coordinate with zero gradient
        continue;
      }
      v += curb_penalty(th(d), log_sx(d), w_ell, p, &dv);
      g(d) += dv;
      const double below = log_floor(d) - th(d);
      if (below > 0) {
        v += below * below / (kFloorWidth * kFloorWidth);
        g(d) -= 2.0 * below / (kFloorWidth * kFloorWidth);
      }
    }
    return v;
  };
  const double ell_factor[] = {1.0, 0.3, 3.0, 0.1, 10.0};
  const double noise_factor[] = {0.1, 0.03, 0.3, 0.01, 0.5};
  // Spread of centred targets, the starts' signal scale (constant targets: a small but valid one).
  auto target_scale = [&](const Eigen::VectorXd& y) {
    const double sy = std::sqrt(y.squaredNorm() / std::max<double>(1.0, static_cast<double>(N - 1)));
    return sy > 1e-12 ? sy : 1e-3;
  };
  auto start_ell = [&](int r) {
    Eigen::VectorXd l = log_sx.array() + std::log(ell_factor[r % 5]);
    for (Eigen::Index d = 0; d < D; ++d)
      if (ignored[static_cast<size_t>(d)]) l(d) = log_flat(d);
      else if (l(d) < log_floor(d)) l(d) = log_floor(d);
    return l;
  };

  if (options.shared_length_scales && E > 1) {
    // One ℓ for every output, each with its own α and σ_n: θ = [log ℓ (D), (log α_a, log σ_n,a)_a],
    // Σ_a (G3)_a + the curbs, minimised jointly. The outputs then share one kernel geometry,
    // which the moment matching computes once for all pairs (filter/moment_matching.hpp).
    Eigen::MatrixXd Yc(N, E);
    Eigen::VectorXd sy(E);
    for (Eigen::Index a = 0; a < E; ++a) {
      if (options.constant_mean) mean(a) = Y.col(a).mean();
      Yc.col(a) = Y.col(a).array() - mean(a);
      sy(a) = target_scale(Yc.col(a));
    }
    auto objective = [&](const Eigen::VectorXd& th, Eigen::VectorXd& g) -> double {
      g.setZero(th.size());
      double v = 0.0, dv = 0.0;
      Eigen::VectorXd ga(D + 2);
      for (Eigen::Index a = 0; a < E; ++a) {
        const double va = se_ard_nlml(X, Yc.col(a), th.head(D), th(D + 2 * a), th(D + 2 * a + 1), &ga);
        if (!std::isfinite(va)) return va;
        v += va;
        g.head(D) += ga.head(D);
        g(D + 2 * a) += ga(D);
        g(D + 2 * a + 1) += ga(D + 1);
        v += curb_penalty(th(D + 2 * a) - th(D + 2 * a + 1), 0.0, w_snr, p, &dv);
        g(D + 2 * a) += dv;
        g(D + 2 * a + 1) -= dv;
      }
      return v + ell_penalty(th, g);
    };
    std::vector<Eigen::VectorXd> starts;
    for (int r = 0; r < options.restarts; ++r) {
      Eigen::VectorXd th(D + 2 * E);
      th.head(D) = start_ell(r);
      for (Eigen::Index a = 0; a < E; ++a) {
        th(D + 2 * a) = std::log(sy(a));
        th(D + 2 * a + 1) = std::log(sy(a) * noise_factor[r % 5]);
      }
      starts.push_back(th);
    }
    MinimizeOptions mo;
    mo.max_iterations = options.max_iterations;
    const MinimizeResult res = minimize_lbfgs(objective, starts, mo);
    require(res.ok, "GP training: no finite likelihood for the shared length-scales");
    for (Eigen::Index a = 0; a < E; ++a) {
      hyper.log_ell.row(a) = res.x.head(D).transpose();
      hyper.log_sf(a) = res.x(D + 2 * a);
      hyper.log_sn(a) = res.x(D + 2 * a + 1);
      if (report) {
        report->nlml.push_back(se_ard_nlml(X, Yc.col(a), res.x.head(D), hyper.log_sf(a), hyper.log_sn(a), nullptr));
        report->iterations.push_back(res.iterations);
        report->evaluations.push_back(res.evaluations);
        report->converged_starts.push_back(res.converged_starts);
      }
    }
    return GpModel(X, Y, std::move(hyper), std::move(mean));
  }

  for (Eigen::Index a = 0; a < E; ++a) {
    if (options.constant_mean) mean(a) = Y.col(a).mean();
    const Eigen::VectorXd y = Y.col(a).array() - mean(a);
    const double sy = target_scale(y);

    auto objective = [&](const Eigen::VectorXd& th, Eigen::VectorXd& g) -> double {
      double v = se_ard_nlml(X, y, th.head(D), th(D), th(D + 1), &g);
      if (!std::isfinite(v)) return v;
      double dv = 0.0;
      v += ell_penalty(th, g);
      v += curb_penalty(th(D) - th(D + 1), 0.0, w_snr, p, &dv);
      g(D) += dv;
      g(D + 1) -= dv;
      return v;
    };

    // trainf.m's start, then shorter/longer length-scales with a lower/higher noise.
    std::vector<Eigen::VectorXd> starts;
    for (int r = 0; r < options.restarts; ++r) {
      Eigen::VectorXd th(D + 2);
      th.head(D) = start_ell(r);
      th(D) = std::log(sy);
      th(D + 1) = std::log(sy * noise_factor[r % 5]);
      starts.push_back(th);
    }
    MinimizeOptions mo;
    mo.max_iterations = options.max_iterations;
    const MinimizeResult res = minimize_lbfgs(objective, starts, mo);
    require(res.ok, "GP training: no finite likelihood for output " + std::to_string(a));
    hyper.log_ell.row(a) = res.x.head(D).transpose();
    hyper.log_sf(a) = res.x(D);
    hyper.log_sn(a) = res.x(D + 1);
    if (report) {
      report->nlml.push_back(se_ard_nlml(X, y, res.x.head(D), res.x(D), res.x(D + 1), nullptr));
      report->iterations.push_back(res.iterations);
      report->evaluations.push_back(res.evaluations);
      report->converged_starts.push_back(res.converged_starts);
    }
  }
  return GpModel(X, Y, std::move(hyper), std::move(mean));
}

}  // namespace tandem::gp
