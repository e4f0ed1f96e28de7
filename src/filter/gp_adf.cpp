// GP-ADF predict / update (math-spec §6). Contract: the header.
#include "tandem/filter/gp_adf.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

#include "small_dense.hpp"
#include "update_core.hpp"
#include "tandem/core/assert.hpp"
#include "tandem/core/error.hpp"
#include "tandem/core/flush_denormals.hpp"

namespace tandem::filter {

GpAdfModel::GpAdfModel(std::shared_ptr<const gp::GpModel> f, std::shared_ptr<const gp::GpModel> h,
                       Targets targets)
    : GpAdfModel(f, h, std::vector<Targets>(f ? static_cast<size_t>(f->d()) : 0, targets)) {}

bool GpAdfModel::all_targets(Targets t) const {
  for (const Targets x : targets_)
    if (x != t) return false;
  return true;
}

GpAdfModel::GpAdfModel(std::shared_ptr<const gp::GpModel> f, std::shared_ptr<const gp::GpModel> h,
                       std::vector<Targets> per_output, bool advanced_inputs)
    : GpAdfModel(std::move(f), std::move(h), std::move(per_output)) {
  require(!advanced_inputs || has_advance_, "GP-ADF: advanced inputs need an advance output (a phase and its rate)");
  advanced_inputs_ = advanced_inputs;
}

GpAdfModel::GpAdfModel(std::shared_ptr<const gp::GpModel> f, std::shared_ptr<const gp::GpModel> h,
                       std::vector<Targets> per_output)
    : f_(std::move(f)), h_(std::move(h)), targets_(std::move(per_output)) {
  require(f_ != nullptr && h_ != nullptr, "GP-ADF: the dynamics and measurement GPs must be set");
  require(targets_.size() == static_cast<size_t>(f_->d()),
          "GP-ADF: " + std::to_string(targets_.size()) + " target conventions for a state of dimension " +
              std::to_string(f_->d()));
  carry_.resize(f_->d());
  for (size_t i = 0; i < targets_.size(); ++i) {
    carry_(static_cast<Eigen::Index>(i)) = targets_[i] == Targets::absolute ? 0.0 : 1.0;
    if (targets_[i] == Targets::advance) {
      require(i + 1 < targets_.size(), "GP-ADF: an advance output needs a rate component after it (output " +
                                           std::to_string(i) + " is the last)");
      has_advance_ = true;
      if (phase_index_ < 0) phase_index_ = static_cast<int>(i);
    }
  }
  for (int a = 0; a < f_->e(); ++a)
    (f_->beta().col(a).cwiseAbs().maxCoeff() == 0.0 ? static_ : dyn_).push_back(a);
  if (static_.empty() || dyn_.empty()) {  // nothing to reduce (or nothing would be left)
    static_.clear();
    dyn_.clear();
    for (int a = 0; a < f_->e(); ++a) dyn_.push_back(a);
    f_dyn_ = f_;
  } else {
    f_dyn_ = std::make_shared<const gp::GpModel>(f_->outputs(dyn_));
    static_mean_.resize(static_cast<Eigen::Index>(static_.size()));
    static_var_.resize(static_cast<Eigen::Index>(static_.size()));
    for (size_t i = 0; i < static_.size(); ++i) {
      static_mean_(static_cast<Eigen::Index>(i)) = f_->mean()(static_[i]);
      static_var_(static_cast<Eigen::Index>(i)) = f_->signal_var(static_[i]) + f_->noise_var(static_[i]);
    }
  }
  require(f_->e() == f_->d(), "GP-ADF: the dynamics GP must map D inputs to D outputs (D = " +
                                  std::to_string(f_->d()) + ", E = " + std::to_string(f_->e()) + ")");
  require(h_->d() == f_->d(), "GP-ADF: the measurement GP must have D = " + std::to_string(f_->d()) +
                                  " inputs, not " + std::to_string(h_->d()));
}

std::string ProgressiveUpdate::validate() const {
  if (max_steps < 1 || max_steps > 64) return "max_steps must be in [1, 64]";
  if (!(std::isfinite(ratio) && ratio > 0.0)) return "ratio must be > 0";
  return "";
}

void GpAdfModel::set_progressive(const ProgressiveUpdate& p) {
  if (const std::string e = p.validate(); !e.empty()) throw Error("GP-ADF: the progressive update's " + e);
  progressive_ = p;
}

std::string RateModes::validate(int state_dim) const {
  if (count < 1 || count > kMaxModes) return "count must be in [1, " + std::to_string(kMaxModes) + "]";
  if (count == 1) return "";
  if (rate_index < 0 || rate_index >= state_dim) return "rate index must be a state component";
  double sum_initial = 0.0;
  for (int j = 0; j < count; ++j) {
    const size_t u = static_cast<size_t>(j);
    if (!(std::isfinite(extra_var[u]) && extra_var[u] >= 0.0)) return "extra variances must be finite and >= 0";
    if (!(std::isfinite(walk[u]) && walk[u] >= 0.0)) return "walks must be finite and >= 0";
    if (!(initial[u] >= 0.0 && initial[u] <= 1.0)) return "initial probabilities must be in [0, 1]";
    sum_initial += initial[u];
    double row = 0.0;
    for (int i = 0; i < count; ++i) {
      const double p = transition[u][static_cast<size_t>(i)];
      if (!(p >= 0.0 && p <= 1.0)) return "transition probabilities must be in [0, 1]";
      row += p;
    }
    if (std::abs(row - 1.0) > 1e-9) return "each transition row must sum to 1";
  }
  if (std::abs(sum_initial - 1.0) > 1e-9) return "initial probabilities must sum to 1";
  return "";
}

RateModes RateModes::two(int rate_index, double extra_var_changing, double p_up, double p_down) {
  if (!(p_up > 0.0 && p_up < 1.0 && p_down > 0.0 && p_down < 1.0))
    throw Error("rate modes: the switching probabilities must be in (0, 1)");
  RateModes r;
  r.count = 2;
  r.rate_index = rate_index;
  r.extra_var[1] = extra_var_changing;
  r.transition[0] = {1.0 - p_up, p_up, 0.0, 0.0};
  r.transition[1] = {p_down, 1.0 - p_down, 0.0, 0.0};
  r.initial[0] = p_down / (p_up + p_down);
  r.initial[1] = p_up / (p_up + p_down);
  return r;
}

void GpAdfModel::set_rate_modes(const RateModes& r) {
  if (const std::string e = r.validate(state_dim()); !e.empty()) throw Error("GP-ADF: the rate modes' " + e);
  rate_modes_ = r;
}

void GpAdfModel::set_observation_step_limit(const Eigen::VectorXd& limit) {
  if (limit.size() != 0 && (limit.size() != obs_dim() || !limit.allFinite() || !(limit.array() > 0.0).all()))
    throw Error("GP-ADF: the observation step limit must be empty or " + std::to_string(obs_dim()) +
                " finite values > 0");
  observation_step_ = limit;
}

GpAdfWorkspace::GpAdfWorkspace(const GpAdfModel& m, int threads)
    : worker_(threads == 2 ? std::make_unique<WorkerThread>() : nullptr),
      wf(m.f_moments(), worker_.get()), wh(m.h(), worker_.get()), Mf(m.state_dim()), mp(m.state_dim()),
      mk(m.state_dim()), mh(m.obs_dim()), r(m.obs_dim()), wr(m.obs_dim()),
      Vf(m.state_dim(), m.state_dim()), Cf(m.state_dim(), m.state_dim()),
      Pp(m.state_dim(), m.state_dim()), Pk(m.state_dim(), m.state_dim()),
      Lp(m.state_dim(), m.state_dim()), Sh(m.obs_dim(), m.obs_dim()), S(m.obs_dim(), m.obs_dim()),
      Ls(m.obs_dim(), m.obs_dim()), Cxh(m.state_dim(), m.obs_dim()), B(m.obs_dim(), m.state_dim()),
      mi(m.state_dim()), Pi(m.state_dim(), m.state_dim()), mh0(m.obs_dim()), wr0(m.obs_dim()),
      S0(m.obs_dim(), m.obs_dim()), Ls0(m.obs_dim(), m.obs_dim()), Cxh0(m.state_dim(), m.obs_dim()) {
  require(threads == 1 || threads == 2, "GP-ADF workspace: threads must be 1 or 2");
  if (m.has_advance()) {
    ma.resize(m.state_dim());
    AP.resize(m.state_dim(), m.state_dim());
  }
  if (!m.static_outputs().empty()) {
    const auto E = static_cast<Eigen::Index>(m.moment_outputs().size());
    Md.resize(E);
    Vd.resize(E, E);
    Cd.resize(m.state_dim(), E);
  }
}

bool GpAdfWorkspace::fits(const GpAdfModel& m) const {
  return wf.fits(m.f_moments()) && wh.fits(m.h()) && (!m.has_advance() || ma.size() == m.state_dim()) &&
         (m.static_outputs().empty() || (Md.size() == static_cast<Eigen::Index>(m.moment_outputs().size()) &&
                                         Cd.rows() == m.state_dim()));
}

// Full moments of f from those of its non-static outputs (GpAdfModel::static_outputs()).
struct StaticMoments {
  template <class VM, class MV, class MC>
  static void scatter(const GpAdfModel& model, const Eigen::VectorXd& Md, const Eigen::MatrixXd& Vd,
                      const Eigen::MatrixXd& Cd, VM& M, MV& V, MC& C) {
    const std::vector<int>& dyn = model.dyn_;
    TANDEM_ASSERT(Md.size() == static_cast<Eigen::Index>(dyn.size()) && Cd.rows() == M.size() &&
                      dyn.size() + model.static_.size() == static_cast<size_t>(M.size()),
                  "StaticMoments: moving and static outputs do not add up to f's outputs");
    V.setZero();
    C.setZero();
    for (size_t i = 0; i < dyn.size(); ++i) {
      const auto ii = static_cast<Eigen::Index>(i);
      M(dyn[i]) = Md(ii);
      C.col(dyn[i]) = Cd.col(ii);
      for (size_t j = 0; j < dyn.size(); ++j) V(dyn[i], dyn[j]) = Vd(ii, static_cast<Eigen::Index>(j));
    }
    for (size_t i = 0; i < model.static_.size(); ++i) {
      const auto ii = static_cast<Eigen::Index>(i);
      M(model.static_[i]) = model.static_mean_(ii);
      V(model.static_[i], model.static_[i]) = model.static_var_(ii);
    }
  }
};

namespace {

void check_fits(const GpAdfModel& model, const GpAdfWorkspace& ws) {
  if (!ws.fits(model)) throw Error("GP-ADF: workspace was built for a model of other dimensions");
}

void check_belief(const GpAdfModel& model, Eigen::Index m, Eigen::Index pr, Eigen::Index pc) {
  const Eigen::Index D = model.state_dim();
  if (m != D || pr != D || pc != D) throw Error("GP-ADF: the belief must be m (D) and P (D×D)");
}

}  // namespace

MomentStatus predict(const GpAdfModel& model, GpAdfWorkspace& ws,
                     const Eigen::Ref<const Eigen::VectorXd>& m,
                     const Eigen::Ref<const Eigen::MatrixXd>& P, Eigen::Ref<Eigen::VectorXd> m_p,
                     Eigen::Ref<Eigen::MatrixXd> P_p) {
  check_fits(model, ws);
  check_belief(model, m.size(), P.rows(), P.cols());
  check_belief(model, m_p.size(), P_p.rows(), P_p.cols());
  const FlushDenormals ftz;  // as in moments(): the cost independent of the belief
  const Eigen::Index D = model.state_dim();
  const bool adv_in = model.advanced_inputs();
  if (adv_in) {
    // f's input belief N(B m, B P Bᵀ), in the advance scratch (ma, AP are rewritten below from
    // m and P, which are not touched before): row/column i gains row/column i + 1 when i advances.
    const std::vector<Targets>& tg = model.targets();
    for (Eigen::Index i = 0; i < D; ++i)
      ws.ma(i) = m(i) + (tg[static_cast<size_t>(i)] == Targets::advance ? m(i + 1) : 0.0);
    ws.AP = P;
    for (Eigen::Index i = 0; i + 1 < D; ++i)
      if (tg[static_cast<size_t>(i)] == Targets::advance) ws.AP.row(i) += ws.AP.row(i + 1);
    for (Eigen::Index i = 0; i + 1 < D; ++i)
      if (tg[static_cast<size_t>(i)] == Targets::advance) ws.AP.col(i) += ws.AP.col(i + 1);
  }
  const Eigen::Ref<const Eigen::VectorXd> mx = adv_in ? Eigen::Ref<const Eigen::VectorXd>(ws.ma) : m;
  const Eigen::Ref<const Eigen::MatrixXd> Px = adv_in ? Eigen::Ref<const Eigen::MatrixXd>(ws.AP) : P;
  MomentStatus st;
  if (model.static_outputs().empty()) {
    st = moments(model.f(), ws.wf, mx, Px, true, ws.Mf, ws.Vf, ws.Cf);
    if (!st.ok()) return st;
  } else {
    st = moments(model.f_moments(), ws.wf, mx, Px, true, ws.Md, ws.Vd, ws.Cd);
    if (!st.ok()) return st;
    StaticMoments::scatter(model, ws.Md, ws.Vd, ws.Cd, ws.Mf, ws.Vf, ws.Cf);
  }
  if (model.all_targets(Targets::delta)) {
    m_p = m + ws.Mf;  // elementwise: safe when m_p aliases m
    for (Eigen::Index j = 0; j < D; ++j)
      for (Eigen::Index i = 0; i < D; ++i) P_p(i, j) = P(i, j) + ws.Vf(i, j) + ws.Cf(i, j) + ws.Cf(j, i);
  } else if (model.all_targets(Targets::absolute)) {
    m_p = ws.Mf;
    P_p = ws.Vf;
  } else if (model.has_advance()) {
    // ξ_k = A ξ_{k−1} + g(ξ_{k−1}), A = diag(a) + Σ e_i e_{i+1}ᵀ over the advance outputs i:
    // Cov = A P Aᵀ + V + A C + (A C)ᵀ. Row i of A has a_i at i and 1 at i + 1 when advance.
    const Eigen::VectorXd& a = model.carry();
    const std::vector<Targets>& tg = model.targets();
    auto adv = [&tg](Eigen::Index i) { return tg[static_cast<size_t>(i)] == Targets::advance; };
    for (Eigen::Index i = 0; i < D; ++i) ws.ma(i) = a(i) * m(i) + (adv(i) ? m(i + 1) : 0.0) + ws.Mf(i);
    for (Eigen::Index l = 0; l < D; ++l)  // AP = A P
      for (Eigen::Index i = 0; i < D; ++i) ws.AP(i, l) = a(i) * P(i, l) + (adv(i) ? P(i + 1, l) : 0.0);
    // Cov[A ξ, g]: A C for inputs ξ; A₀ C for the advanced inputs B ξ (A = A₀ B).
    const bool cross_adv = !adv_in;
    for (Eigen::Index j = 0; j < D; ++j)
      for (Eigen::Index i = 0; i < D; ++i) {
        const double ac_ij = a(i) * ws.Cf(i, j) + (cross_adv && adv(i) ? ws.Cf(i + 1, j) : 0.0);
        const double ac_ji = a(j) * ws.Cf(j, i) + (cross_adv && adv(j) ? ws.Cf(j + 1, i) : 0.0);
        P_p(i, j) = a(j) * ws.AP(i, j) + (adv(j) ? ws.AP(i, j + 1) : 0.0) + ws.Vf(i, j) + ac_ij + ac_ji;
      }
    m_p = ws.ma;
  } else {
    // ξ_k = A ξ_{k−1} + g(ξ_{k−1}): Cov = A P A + V + A C + Cᵀ A (C = Cov[ξ_{k−1}, g]).
    const Eigen::VectorXd& a = model.carry();
    m_p = a.cwiseProduct(m) + ws.Mf;  // elementwise: safe when m_p aliases m
    for (Eigen::Index j = 0; j < D; ++j)
      for (Eigen::Index i = 0; i < D; ++i)
        P_p(i, j) = a(i) * a(j) * P(i, j) + ws.Vf(i, j) + a(i) * ws.Cf(i, j) + a(j) * ws.Cf(j, i);
  }
  detail::symmetrise(P_p);
  // A finite belief far outside the data can still overflow (∞ − ∞ in the advance, a huge m
  // times a vanishing weight): such a prediction fails rather than becoming a NaN belief that
  // would reach the command's sd. O(D²), the same cost on every step.
  if (!m_p.allFinite() || !P_p.allFinite()) {
    st.code = MomentCode::non_finite_output;
    return st;
  }
  TANDEM_ASSERT(detail::exactly_symmetric(P_p), "predict: P_p not symmetric after symmetrise");
  return st;
}

namespace {

StepResult update_impl(const GpAdfModel& model, GpAdfWorkspace& ws,
                       const Eigen::Ref<const Eigen::VectorXd>& m_pred,
                       const Eigen::Ref<const Eigen::MatrixXd>& P_pred, const Eigen::Ref<const Eigen::VectorXd>& pi,
                       const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi, Eigen::Ref<Eigen::VectorXd> m_out,
                       Eigen::Ref<Eigen::MatrixXd> P_out, const ProgressiveUpdate& opt,
                       double gate = std::numeric_limits<double>::infinity(),
                       double soften = std::numeric_limits<double>::infinity(), const PhaseSlip& slip = PhaseSlip{}) {
  check_fits(model, ws);
  if (slip.on() && slip.index >= model.state_dim())
    throw Error("GP-ADF update: the phase-slip index is outside the state");
  check_belief(model, m_pred.size(), P_pred.rows(), P_pred.cols());
  check_belief(model, m_out.size(), P_out.rows(), P_out.cols());
  const Eigen::Index F = model.obs_dim();
  if (pi.size() != F || Sigma_pi.rows() != F || Sigma_pi.cols() != F)
    throw Error("GP-ADF update: pi must have F entries and Sigma_pi must be F×F");

  if (!pi.allFinite() || !Sigma_pi.allFinite()) {
    StepResult res;
    res.code = StepCode::non_finite_observation;
    return res;
  }
  const FlushDenormals ftz;  // the Kalman part too (a far-off belief's C_xh is subnormal)
  // The code below reads the predicted belief from the workspace (contiguous, sized there).
  if (m_pred.data() != ws.mp.data()) ws.mp = m_pred;
  if (P_pred.data() != ws.Pp.data()) ws.Pp = P_pred;
  const gp::GpModel& h = model.h();
  auto mm = [&h, &ws](const auto& m, const auto& P) {
    return moments(h, ws.wh, m, P, true, ws.mh, ws.Sh, ws.Cxh);
  };
  // The part of S_h a sub-update tempers: E_x[var_i(x)] + σ_n,i² at the belief of the last
  // moments() call (the GP's own uncertainty and its noise; moment_matching.hpp: pair_tr(i) =
  // tr(K̃_i⁻¹Q^{ii}), clamped at 0 as there).
  auto noise = [&h, &ws](int i) { return std::max(0.0, h.signal_var(i) - ws.wh.pair_tr(i)) + h.noise_var(i); };
  return detail::update_core(ws, static_cast<int>(F), model.state_dim(), mm, noise, pi, Sigma_pi, opt, m_out,
                             P_out, gate, soften, slip);
}

}  // namespace

StepResult update(const GpAdfModel& model, GpAdfWorkspace& ws,
                  const Eigen::Ref<const Eigen::VectorXd>& m_pred,
                  const Eigen::Ref<const Eigen::MatrixXd>& P_pred, const Eigen::Ref<const Eigen::VectorXd>& pi,
                  const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi, Eigen::Ref<Eigen::VectorXd> m_out,
                  Eigen::Ref<Eigen::MatrixXd> P_out, double gate, double soften, const PhaseSlip& slip) {
  if (std::isnan(gate) || !(soften > 0.0)) throw Error("GP-ADF update: the gate must not be NaN, soften must be > 0");
  return update_impl(model, ws, m_pred, P_pred, pi, Sigma_pi, m_out, P_out, model.progressive(), gate, soften, slip);
}

StepResult update_progressive(const GpAdfModel& model, GpAdfWorkspace& ws,
                              const Eigen::Ref<const Eigen::VectorXd>& m_pred,
                              const Eigen::Ref<const Eigen::MatrixXd>& P_pred,
                              const Eigen::Ref<const Eigen::VectorXd>& pi,
                              const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi, Eigen::Ref<Eigen::VectorXd> m_out,
                              Eigen::Ref<Eigen::MatrixXd> P_out, const ProgressiveUpdate& opt) {
  if (const std::string e = opt.validate(); !e.empty()) throw Error("GP-ADF update_progressive: " + e);
  return update_impl(model, ws, m_pred, P_pred, pi, Sigma_pi, m_out, P_out, opt);
}

StepResult step(const GpAdfModel& model, GpAdfWorkspace& ws, Eigen::Ref<Eigen::VectorXd> m,
                Eigen::Ref<Eigen::MatrixXd> P, const Eigen::Ref<const Eigen::VectorXd>& pi,
                const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi) {
  check_fits(model, ws);
  check_belief(model, m.size(), P.rows(), P.cols());
  const Eigen::Index F = model.obs_dim();
  if (pi.size() != F || Sigma_pi.rows() != F || Sigma_pi.cols() != F)
    throw Error("GP-ADF step: pi must have F entries and Sigma_pi must be F×F");

  StepResult res;
  if (!pi.allFinite() || !Sigma_pi.allFinite()) {  // before the prediction: nothing computed
    res.code = StepCode::non_finite_observation;
    return res;
  }
  res.predict = predict(model, ws, m, P, ws.mp, ws.Pp);
  if (!res.predict.ok()) {
    res.code = StepCode::predict_failed;
    return res;
  }
  const MomentStatus predicted = res.predict;
  res = update(model, ws, ws.mp, ws.Pp, pi, Sigma_pi, m, P);
  res.predict = predicted;
  res.out_of_support = res.out_of_support || predicted.any_out_of_support();
  return res;
}

LookaheadResult lookahead(const GpAdfModel& model, GpAdfWorkspace& ws,
                          const Eigen::Ref<const Eigen::VectorXd>& m,
                          const Eigen::Ref<const Eigen::MatrixXd>& P, Eigen::Ref<Eigen::MatrixXd> means,
                          Eigen::Ref<Eigen::MatrixXd> covs) {
  check_fits(model, ws);
  check_belief(model, m.size(), P.rows(), P.cols());
  const Eigen::Index D = model.state_dim(), k = means.cols();
  if (means.rows() != D || covs.rows() != D || covs.cols() != k * D)
    throw Error("GP-ADF lookahead: means must be D×k and covs D×(k·D)");
  LookaheadResult res;
  ws.mk = m;
  ws.Pk = P;
  for (Eigen::Index j = 0; j < k; ++j) {
    res.status = predict(model, ws, ws.mk, ws.Pk, ws.mk, ws.Pk);
    if (!res.status.ok()) return res;
    means.col(j) = ws.mk;
    covs.middleCols(j * D, D) = ws.Pk;
    ++res.steps;
  }
  return res;
}

}  // namespace tandem::filter
