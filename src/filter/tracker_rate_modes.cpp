// filter::Tracker's interacting multiple-model estimator over rate modes (tracker.hpp "Rate
// modes", docs/filter.md "Rate modes"): the moment-matched mixture of the mode beliefs, each
// mode's mixed prediction, and the update of every mode with the mode probabilities. The rest of
// the tracker (the belief over time, the innovation gate) is in tracker.cpp.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "tandem/filter/tracker.hpp"

namespace tandem::filter {

void Tracker::mixture(const Eigen::VectorXd& w, const std::vector<Eigen::VectorXd>& ms,
                      const std::vector<Eigen::MatrixXd>& Ps, Eigen::VectorXd& m, Eigen::MatrixXd& P) {
  // Σ w_j m_j and Σ w_j (P_j + (m_j − m)(m_j − m)ᵀ), in loops (no temporaries).
  const Eigen::Index D = m.size();
  m.setZero();
  for (Eigen::Index j = 0; j < w.size(); ++j) m.noalias() += w(j) * ms[static_cast<size_t>(j)];
  P.setZero();
  for (Eigen::Index j = 0; j < w.size(); ++j) {
    const size_t u = static_cast<size_t>(j);
    d_.noalias() = ms[u] - m;
    for (Eigen::Index b = 0; b < D; ++b)
      for (Eigen::Index a = 0; a < D; ++a) P(a, b) += w(j) * (Ps[u](a, b) + d_(a) * d_(b));
  }
  for (Eigen::Index b = 0; b < D; ++b)
    for (Eigen::Index a = b + 1; a < D; ++a) P(a, b) = P(b, a) = 0.5 * (P(a, b) + P(b, a));
}

namespace {

// Estimate projection onto ξ_r ≥ 0 (Simon 2010, "Kalman filtering with state constraints"): a
// belief whose mean of ξ_r is negative is moved along its regression on ξ_r to the nearest mean
// with ξ_r = 0, m' = m − P_{·r} m_r / P_rr; P is kept. The phase rate is a person's pace through
// the motion and never negative: a wide changing mode can otherwise let the phase run backwards
// out of the demonstrations (a slow person at the start, where the motion says little).
void project_nonnegative(Eigen::VectorXd& m, const Eigen::MatrixXd& P, Eigen::Index r) {
  const double v = P(r, r);
  if (!(m(r) < 0.0) || !(v > 0.0) || !std::isfinite(v)) return;
  const double k = m(r) / v;
  for (Eigen::Index i = 0; i < m.size(); ++i) m(i) -= k * P(i, r);
  m(r) = 0.0;
}

}  // namespace

MomentStatus Tracker::predict_modes() {
  const RateModes& rm = model_.rate_modes();
  const int M = rm.count;
  const Eigen::Index r = rm.rate_index;
  MomentStatus status;
  for (int j = 0; j < M; ++j) {
    const size_t uj = static_cast<size_t>(j);
    double c = 0.0;
    for (int i = 0; i < M; ++i) c += rm.transition[static_cast<size_t>(i)][uj] * mu_(i);
    cn_(j) = c;
    // The mixed belief mode j starts from: Σ_i w_i N(m_i, P_i), w_i = Π_ij μ_i / c_j.
    for (int i = 0; i < M; ++i)
      wmix_(i) = c > 0.0 ? rm.transition[static_cast<size_t>(i)][uj] * mu_(i) / c : (i == j ? 1.0 : 0.0);
    mixture(wmix_, mj_, Pj_, m0_, P0_);
    const MomentStatus st = filter::predict(model_, ws_, m0_, P0_, mnj_[uj], Pnj_[uj]);
    if (!st.ok()) return st;
    if (j == 0) status = st;
    status.clamped_variances = std::max(status.clamped_variances, st.clamped_variances);
    status.out_of_support = std::max(status.out_of_support, st.out_of_support);
    Pnj_[uj](r, r) += rm.extra_var[uj];
    project_nonnegative(mnj_[uj], Pnj_[uj], r);  // a person's pace is never negative
  }
  cn_ /= cn_.sum();
  mixture(cn_, mnj_, Pnj_, mn_, Pn_);
  return status;
}

StepResult Tracker::update_modes(long k, bool from_prepared, bool jump, const Eigen::Ref<const Eigen::VectorXd>& pi,
                                 const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  // A mode never dies: a probability stays at least this, so a mode can take over again.
  constexpr double kFloor = 1e-9;
  const std::vector<Eigen::VectorXd>& pm = from_prepared ? mnj_ : mj_;
  const std::vector<Eigen::MatrixXd>& pP = from_prepared ? Pnj_ : Pj_;
  const Eigen::VectorXd& c = from_prepared ? cn_ : mu_;
  const bool open = open_for(k);
  const double thr = threshold_for(k);
  StepResult res;
  res.nis = inf;
  mh_.setZero();
  for (Eigen::Index j = 0; j < c.size(); ++j) {
    const size_t u = static_cast<size_t>(j);
    // Every mode is updated (no early gate: the same work whatever the observation).
    const StepResult rj = filter::update(model_, ws_, pm[u], pP[u], pi, Sigma_pi, mo_[u], Po_[u], inf, open ? thr : inf);
    if (!rj.ok()) {
      gate_after(k, rj, thr, jump);
      return rj;  // nothing swapped: the belief is kept
    }
    if (j == 0) res.update = rj.update;
    res.update.out_of_support = std::max(res.update.out_of_support, rj.update.out_of_support);
    res.nis = std::min(res.nis, rj.nis);
    res.inflation = std::max(res.inflation, rj.inflation);
    res.jitter = std::max(res.jitter, rj.jitter);
    res.out_of_support = res.out_of_support || rj.out_of_support;
    ll_(j) = std::log(std::max(c(j), 1e-300)) + rj.log_likelihood;
    mh_.noalias() += c(j) * ws_.mh;
  }
  const double lmax = ll_.maxCoeff();
  res.log_likelihood = lmax + std::log((ll_.array() - lmax).exp().sum());
  if (jump || (!open && res.nis > thr)) {  // a jump, or no mode explains it: gated, every mode stays its prediction
    res.code = StepCode::gated;
    gate_after(k, res, thr, jump);
    return res;
  }
  for (Eigen::Index j = 0; j < c.size(); ++j) mo_mu_(j) = std::max(kFloor, std::exp(ll_(j) - res.log_likelihood));
  mo_mu_ /= mo_mu_.sum();
  for (size_t u = 0; u < mj_.size(); ++u) {
    project_nonnegative(mo_[u], Po_[u], model_.rate_modes().rate_index);
    mj_[u].swap(mo_[u]);
    Pj_[u].swap(Po_[u]);
  }
  mu_.swap(mo_mu_);
  mixture(mu_, mj_, Pj_, m_, P_);
  gate_after(k, res, thr, jump);
  return res;
}

}  // namespace tandem::filter
