#include "tandem/model/sequence_filter.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "tandem/core/error.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/filter/moment_matching.hpp"
#include "tandem/filter/tracker.hpp"

namespace tandem::model {

FilteredSequence filter_sequence(const TaskModel& task, const Eigen::MatrixXd& obs,
                                 const Eigen::MatrixXd& Sigma_pi, const filter::InnovationGate& gate) {
  return filter_sequence(task, obs, std::vector<Eigen::MatrixXd>(static_cast<size_t>(obs.rows()), Sigma_pi), gate);
}

FilteredSequence filter_sequence(const TaskModel& task, const Eigen::MatrixXd& obs,
                                 const std::vector<Eigen::MatrixXd>& Sigma_pis, const filter::InnovationGate& gate) {
  require(task.filter != nullptr, "filter: task has no model");
  const filter::GpAdfModel& model = *task.filter;
  const int D = model.state_dim(), F = model.obs_dim();
  const Eigen::Index T = obs.rows();
  require(T >= 1 && obs.cols() == F, "filter: observations must be T×" + std::to_string(F) +
                                          " (got " + std::to_string(obs.rows()) + "×" +
                                          std::to_string(obs.cols()) + ")");
  require(obs.allFinite(), "filter: observations contain NaN or Inf");
  require(Sigma_pis.size() == static_cast<size_t>(T), "filter: one Sigma_pi per observation");
  for (const auto& Sp : Sigma_pis)
    require(Sp.rows() == F && Sp.cols() == F && Sp.allFinite(), "filter: Sigma_pi must be a finite F×F matrix");
  const double nan = std::numeric_limits<double>::quiet_NaN();

  FilteredSequence out;
  out.mean.resize(T, D);
  out.sd.resize(T, D);
  out.innovation = Eigen::MatrixXd::Constant(T, F, nan);
  out.log_lik = Eigen::VectorXd::Constant(T, nan);
  out.nis = Eigen::VectorXd::Constant(T, nan);
  out.status.assign(static_cast<size_t>(T), 0);
  out.out_of_support.assign(static_cast<size_t>(T), 0);
  out.jitter.assign(static_cast<size_t>(T), 0.0);

  filter::Tracker tracker(model, 1, gate);
  tracker.reset(task.initial_mean, task.initial_cov);
  const Eigen::VectorXd& m = tracker.mean();
  const Eigen::MatrixXd& P = tracker.cov();
  out.mode_p.resize(T, tracker.modes());
  out.mode_p.row(0) = tracker.mode_probabilities().transpose();
  constexpr double kLog2Pi = 1.8378770664093454836;

  // Row 0: the prior, with the predictive density of π_0 under h at it (diagnostics only: the
  // belief is not updated, so a workspace of its own).
  {
    filter::GpAdfWorkspace ws(model);
    const filter::MomentStatus st =
        filter::moments(model.h(), ws.wh, m, P, true, ws.mh, ws.Sh, ws.Cxh);
    out.mean.row(0) = m.transpose();
    out.sd.row(0) = P.diagonal().cwiseMax(0.0).cwiseSqrt().transpose();
    if (st.ok()) {
      const Eigen::MatrixXd S = ws.Sh + Sigma_pis[0];
      Eigen::LLT<Eigen::MatrixXd> llt(S);
      const Eigen::VectorXd r = obs.row(0).transpose() - ws.mh;
      out.innovation.row(0) = r.transpose();
      if (llt.info() == Eigen::Success) {
        const Eigen::VectorXd w = llt.matrixL().solve(r);
        const Eigen::MatrixXd L = llt.matrixL();
        out.log_lik(0) = -0.5 * w.squaredNorm() - L.diagonal().array().log().sum() - 0.5 * F * kLog2Pi;
        out.nis(0) = w.squaredNorm();
      }
      out.out_of_support[0] = st.any_out_of_support() ? 1 : 0;
    } else {
      out.status[0] = static_cast<int>(filter::StepCode::update_failed);
    }
  }
  std::vector<double> times;
  times.reserve(static_cast<size_t>(std::max<Eigen::Index>(0, T - 1)));
  Eigen::VectorXd pi(F);
  for (Eigen::Index k = 1; k < T; ++k) {
    pi = obs.row(k).transpose();
    const auto t0 = std::chrono::steady_clock::now();
    const filter::StepResult r = tracker.update(pi, Sigma_pis[static_cast<size_t>(k)]);
    const auto t1 = std::chrono::steady_clock::now();
    times.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    const auto ks = static_cast<size_t>(k);
    out.status[ks] = static_cast<int>(r.code);
    out.out_of_support[ks] = r.out_of_support ? 1 : 0;
    out.jitter[ks] = r.jitter;
    if (r.ok() || r.code == filter::StepCode::gated) {
      out.innovation.row(k) = (pi - tracker.predicted_observation()).transpose();
      out.log_lik(k) = r.log_likelihood;
      out.nis(k) = r.nis;
    }
    out.mean.row(k) = m.transpose();
    out.sd.row(k) = P.diagonal().cwiseMax(0.0).cwiseSqrt().transpose();
    out.mode_p.row(k) = tracker.mode_probabilities().transpose();
  }
  out.gated = tracker.gated();
  out.jumps = tracker.jumps();
  out.reacquisitions = tracker.reacquisitions();
  out.slips = tracker.slips();
  if (!times.empty()) {
    std::nth_element(times.begin(), times.begin() + static_cast<long>(times.size() / 2), times.end());
    out.step_us_median = times[times.size() / 2];
  }
  return out;
}

Eigen::MatrixXd resample(const io::Demonstration& d, double period) {
  require(period > 0 && std::isfinite(period), "resample: period must be > 0");
  require(d.samples() >= 1, "resample: empty demonstration");
  const int K = static_cast<int>(std::floor(d.duration() / period + 1e-9)) + 1;
  Eigen::MatrixXd out(K, d.n_dof());
  Eigen::Index j = 0;
  for (int k = 0; k < K; ++k) {
    const double t = std::min(k * period, d.duration());
    while (j + 1 < d.samples() - 1 && d.time(j + 1) < t) ++j;
    if (d.samples() == 1) {
      out.row(k) = d.position.row(0);
      continue;
    }
    const Eigen::Index a = std::min<Eigen::Index>(j, d.samples() - 2);
    const double w = (t - d.time(a)) / (d.time(a + 1) - d.time(a));
    out.row(k) = (1 - w) * d.position.row(a) + w * d.position.row(a + 1);
  }
  return out;
}

}  // namespace tandem::model
