// Noise calibration of a trained task model: each output's noise raised to its error on
// demonstrations it has not seen (calibrate_noise), and the inflation κ of h's noise that makes
// the filter's innovations consistent over held-out folds (calibrate_inflation).
#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include <Eigen/Cholesky>

#include "tandem/core/chi_square.hpp"
#include "tandem/core/error.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/filter/tracker.hpp"
#include "training_internal.hpp"

namespace tandem::model::detail {

// Noise of output a raised to what the GP makes on demonstrations it has not seen: for each
// demonstration g, the GP (same hyper-parameters) on the other demonstrations' points predicts
// g's points; σ_n² ← max(σ_n², τ · mean over points of (residual² − latent variance)), τ the
// residuals' correlation length below. A GP trained
// on few demonstrations explains their points with little noise, and a filter that trusts that
// noise on a new person is over-confident (docs/model.md "Style state").
void calibrate_noise(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y, const std::vector<int>& group,
                     const std::vector<char>& which, gp::GpHyper& h, const Eigen::VectorXd& mean) {
  const Eigen::Index N = X.rows();
  int G = 0;
  for (int g : group) G = std::max(G, g + 1);
  if (G < 3) return;
  for (Eigen::Index a = 0; a < Y.cols(); ++a) {
    if (!which[static_cast<size_t>(a)]) continue;
    const Eigen::VectorXd ell = h.log_ell.row(a).transpose();
    const double sn2 = std::exp(2.0 * h.log_sn(a)), sf2 = std::exp(2.0 * h.log_sf(a));
    double sum = 0.0, sum_means = 0.0;
    long count = 0;
    for (int g = 0; g < G; ++g) {
      std::vector<int> in, out;
      for (Eigen::Index i = 0; i < N; ++i) (group[static_cast<size_t>(i)] == g ? out : in).push_back(static_cast<int>(i));
      if (in.size() < 2 || out.empty()) continue;
      const Eigen::MatrixXd Xi = rows_of(X, in), Xo = rows_of(X, out);
      Eigen::VectorXd yi(static_cast<Eigen::Index>(in.size())), yo(static_cast<Eigen::Index>(out.size()));
      for (size_t k = 0; k < in.size(); ++k) yi(static_cast<Eigen::Index>(k)) = Y(in[k], a) - mean(a);
      for (size_t k = 0; k < out.size(); ++k) yo(static_cast<Eigen::Index>(k)) = Y(out[k], a) - mean(a);
      Eigen::MatrixXd K = gp::se_ard_gram(Xi, Xi, ell, h.log_sf(a));
      K.diagonal().array() += sn2;
      const Eigen::LLT<Eigen::MatrixXd> llt(K);
      if (llt.info() != Eigen::Success) continue;
      const Eigen::MatrixXd Ks = gp::se_ard_gram(Xo, Xi, ell, h.log_sf(a));
      const Eigen::VectorXd pred = Ks * llt.solve(yi);
      const Eigen::MatrixXd V = llt.matrixL().solve(Ks.transpose());
      double rs = 0.0;
      for (Eigen::Index k = 0; k < yo.size(); ++k) {
        const double r = yo(k) - pred(k), var = std::max(0.0, sf2 - V.col(k).squaredNorm());
        sum += r * r - var;
        rs += r;
        ++count;
      }
      sum_means += rs * rs / double(yo.size());  // n_g · (mean residual)²
    }
    double ms = count > 0 ? sum / double(count) : 0.0;
    // Residuals on one demonstration are correlated in time (a person's offset persists), but a
    // filter treats each step's as independent evidence. Their effective correlation length
    // τ = mean_g(n_g · r̄_g²) / mean(r²) (1 for white residuals, n_g for a constant offset)
    // scales the variance so that τ correlated steps carry one step's worth of evidence.
    if (ms > 0) ms *= std::max(1.0, (sum_means / double(G)) / ms);
    if (ms > sn2) h.log_sn(a) = 0.5 * std::log(ms);
  }
}

namespace {

// Mean normalised innovation squared (and the joints' 95 % coverage) of `model` on the
// demonstrations `which`, every step observed from step 1 on, from N(m0, P0); each
// demonstration's NIS values appended to `values` as one series.
double mean_nis(const filter::GpAdfModel& model, const std::vector<Eigen::MatrixXd>& obs,
                const std::vector<Eigen::MatrixXd>& truth, const std::vector<int>& which,
                const Eigen::VectorXd& m0, const Eigen::MatrixXd& P0, double& coverage, long& count,
                std::vector<std::vector<double>>& values) {
  filter::Tracker tracker(model, 1, filter::InnovationGate::off());  // the daemon's belief holder; every innovation counts
  const Eigen::Index F = model.obs_dim();
  const Eigen::MatrixXd Z = Eigen::MatrixXd::Zero(F, F);
  double sum = 0.0, inside = 0.0;
  long n = 0, nq = 0;
  const Eigen::VectorXd& m = tracker.mean();
  const Eigen::MatrixXd& P = tracker.cov();
  for (int r : which) {
    const Eigen::MatrixXd& x = truth[static_cast<size_t>(r)];
    const Eigen::MatrixXd& y = obs[static_cast<size_t>(r)];
    const Eigen::Index Dq = x.cols();
    tracker.reset(m0, P0);
    values.emplace_back();
    for (Eigen::Index k = 1; k < y.rows(); ++k) {
      const Eigen::VectorXd pi = y.row(k).transpose();
      const filter::StepResult res = tracker.update(pi, Z);
      if (!res.ok()) continue;
      sum += tracker.workspace().wr.squaredNorm();
      values.back().push_back(tracker.workspace().wr.squaredNorm());
      ++n;
      for (Eigen::Index q = 0; q < Dq; ++q, ++nq)
        inside += std::abs(x(k, q) - m(q)) <= 1.959964 * std::sqrt(std::max(0.0, P(q, q)));
    }
  }
  coverage = nq > 0 ? inside / double(nq) : 0.0;
  count = n;
  return n > 0 ? sum / double(n) : 0.0;
}

}  // namespace

// κ for h's noise variance (TrainOptions::calibration_folds): per fold, a filter of the same
// hyper-parameters on the other folds' training points and initial states runs on the fold's
// demonstrations; κ by secant steps on log NIS(log κ) until the pooled mean NIS is F (κ ≥ 1).
Calibration calibrate_inflation(const filter::GpAdfModel& full, const std::vector<filter::Targets>& targets,
                                const std::vector<int>& gf, const std::vector<int>& gh, const GridSequences& seq,
                                const Eigen::MatrixXd& first, const TrainOptions& options, const StateLayout& layout,
                                const SparsePool* pool) {
  const int R = static_cast<int>(seq.state.size()), K = options.calibration_folds;
  // Recorded samples in, recorded robot to cover, when known; else the smoothed grid sequences.
  const bool raw = seq.raw_obs.size() == seq.state.size() && seq.raw_joints.size() == seq.state.size();
  std::vector<Eigen::MatrixXd> truth;
  for (size_t r = 0; r < seq.state.size(); ++r)
    truth.push_back(raw ? seq.raw_joints[r] : Eigen::MatrixXd(seq.state[r].leftCols(layout.joint_dims())));
  const std::vector<Eigen::MatrixXd>& obs = raw ? seq.raw_obs : seq.obs;
  const gp::GpModel& f = full.f();
  const gp::GpModel& h = full.h();
  require(pool ? f.sparse() && h.sparse() : !f.sparse() && !h.sparse(),
          "noise calibration: a sparse model needs its pool, an exact one none");
  struct Fold {
    std::shared_ptr<const gp::GpModel> f;
    Eigen::MatrixXd Xh, Yh, Xh_data;  // h's points and targets (sparse: inducing points, pool rows)
    std::vector<int> held;
    Eigen::VectorXd m0;
    Eigen::MatrixXd P0;
  };
  std::vector<Fold> folds;
  for (int k = 0; k < K; ++k) {
    Fold fo;
    std::vector<int> in_f, in_h, in_r;
    for (int r = 0; r < R; ++r) (r % K == k ? fo.held : in_r).push_back(r);
    for (size_t i = 0; i < gf.size(); ++i) if (gf[i] % K != k) in_f.push_back(static_cast<int>(i));
    for (size_t i = 0; i < gh.size(); ++i) if (gh[i] % K != k) in_h.push_back(static_cast<int>(i));
    if (fo.held.empty() || in_f.size() < 2 || in_h.size() < 2 || in_r.size() < 2) continue;
    if (pool) {
      std::vector<int> pf, ph;  // the other folds' pool rows
      for (size_t i = 0; i < pool->group_f.size(); ++i) if (pool->group_f[i] % K != k) pf.push_back(static_cast<int>(i));
      for (size_t i = 0; i < pool->group_h.size(); ++i) if (pool->group_h[i] % K != k) ph.push_back(static_cast<int>(i));
      fo.f = std::make_shared<const gp::GpModel>(gp::GpModel::fitc(rows_of(f.inputs(), in_f), rows_of(pool->Xf, pf),
                                                                   rows_of(pool->Yf, pf), f.hyper(), f.mean()));
      fo.Xh = rows_of(h.inputs(), in_h);
      fo.Xh_data = rows_of(pool->Xh, ph);
      fo.Yh = rows_of(pool->Yh, ph);
    } else {
      fo.f = std::make_shared<const gp::GpModel>(rows_of(f.inputs(), in_f), rows_of(f.targets(), in_f), f.hyper(), f.mean());
      fo.Xh = rows_of(h.inputs(), in_h);
      fo.Yh = rows_of(h.targets(), in_h);
    }
    initial_belief(rows_of(first, in_r), options, layout, fo.m0, fo.P0);
    folds.push_back(std::move(fo));
  }
  Calibration c;
  if (folds.empty()) return c;
  const double F = full.obs_dim();
  std::vector<std::vector<double>> values;  // every fold NIS of the last pooled() call, per demonstration
  auto pooled = [&](double kappa, double& cov) {
    double sum = 0.0, csum = 0.0;
    long n = 0;
    values.clear();
    for (const Fold& fo : folds) {
      gp::GpHyper hh = h.hyper();
      hh.log_sn.array() += 0.5 * std::log(kappa);
      auto hk = pool ? std::make_shared<const gp::GpModel>(gp::GpModel::fitc(fo.Xh, fo.Xh_data, fo.Yh, std::move(hh), h.mean()))
                     : std::make_shared<const gp::GpModel>(fo.Xh, fo.Yh, std::move(hh), h.mean());
      filter::GpAdfModel m(fo.f, hk, targets, full.advanced_inputs());
      m.set_rate_modes(full.rate_modes());  // the filter tandemd runs (one or more rate modes)
      double cv = 0.0;
      long cnt = 0;
      const double nis = mean_nis(m, obs, truth, fo.held, fo.m0, fo.P0, cv, cnt, values);
      sum += nis * double(cnt);
      csum += cv * double(cnt);
      n += cnt;
    }
    cov = n > 0 ? csum / double(n) : 0.0;
    return n > 0 ? sum / double(n) : F;
  };
  double cov = 0.0;
  double nis = pooled(1.0, cov);
  c.nis_before = nis;
  // Secant steps on log NIS against log κ (the first step κ = NIS / F), κ ≥ 1.
  double lk_prev = 0.0, ln_prev = std::log(nis);
  for (int it = 0; it < options.calibration_iterations && nis > F * (1.0 + 1e-3); ++it) {
    double lk = std::log(c.kappa) + std::log(nis / F);
    if (it > 0) {
      const double slope = (std::log(nis) - ln_prev) / (std::log(c.kappa) - lk_prev);
      if (std::isfinite(slope) && slope < -1e-3)
        lk = std::log(c.kappa) + std::clamp((std::log(F) - std::log(nis)) / slope, -2.0, 2.0);
    }
    lk_prev = std::log(c.kappa);
    ln_prev = std::log(nis);
    c.kappa = std::exp(std::max(0.0, lk));
    nis = pooled(c.kappa, cov);
  }
  c.nis_after = nis;
  std::vector<double> all;
  for (const auto& v : values) all.insert(all.end(), v.begin(), v.end());
  if (all.empty()) return c;
  const auto at = all.begin() + static_cast<long>(0.99 * double(all.size() - 1));
  std::nth_element(all.begin(), at, all.end());
  c.nis_q99 = *at;
  // The gate's scale: the folds' 99th NIS percentile against χ²_F's (≤ 1: κ already raised an
  // over-confident h). The tail, not the mean: real innovations are heavier-tailed than χ².
  const double chi2 = chi_square_quantile_upper(0.01, full.obs_dim());
  c.nis_scale = std::clamp(c.nis_q99 / chi2, 1e-3, 1.0);
  // The novelty monitor's r = NIS / scale on these unseen demonstrations, capped as the monitor
  // caps it (recognise::NoveltyMonitor, at its default threshold χ²_F(0.99)): its variance, and
  // its lag-1 autocorrelation within a demonstration (each series about its own mean), so that
  // the monitor's margin is the real noise of its average, not that of independent χ² samples.
  double s1 = 0.0, s2 = 0.0, num = 0.0, den = 0.0;
  long n = 0;
  for (const auto& v : values) {
    if (v.size() < 2) continue;
    std::vector<double> r(v.size());
    for (size_t k = 0; k < v.size(); ++k) r[k] = std::min(v[k] / c.nis_scale, 2.0 * chi2);
    double m = 0.0;
    for (double x : r) m += x;
    m /= double(r.size());
    for (size_t k = 0; k < r.size(); ++k) {
      s1 += r[k];
      s2 += r[k] * r[k];
      den += (r[k] - m) * (r[k] - m);
      if (k > 0) num += (r[k] - m) * (r[k - 1] - m);
    }
    n += static_cast<long>(r.size());
  }
  if (n >= 2 && den > 0.0) {
    const double mean = s1 / double(n);
    c.r_variance = std::max(0.0, s2 / double(n) - mean * mean);
    c.r_autocorrelation = std::clamp(num / den, 0.0, 0.999);
  }
  return c;
}

}  // namespace tandem::model::detail
