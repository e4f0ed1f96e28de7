#include "tandem/filter/tracker.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "tandem/core/chi_square.hpp"
#include "tandem/core/error.hpp"

namespace tandem::filter {

std::string InnovationGate::validate() const {
  if (!(false_alarm >= 0.0 && false_alarm <= 0.5)) return "false-alarm rate must be in [0, 0.5] (0: off)";
  if (reacquire_after < 0) return "re-acquisition run must be >= 0 steps (0: never)";
  if (!(nis_scale >= 1e-3 && nis_scale <= 1.0)) return "NIS scale must be in [0.001, 1]";
  if (!(jump_factor >= 0.0 && jump_factor <= 1e6)) return "jump factor must be in [0, 1e6] (0: off)";
  if (!(phase_slip >= 0.0 && phase_slip <= 1.0)) return "phase-slip shift must be in [0, 1] (0: off)";
  return "";
}

InnovationGate InnovationGate::for_period(double period_s, double false_alarm, double reacquire_s, double nis_scale,
                                          double jump_factor, double phase_slip) {
  if (!(std::isfinite(period_s) && period_s > 0.0)) throw Error("innovation gate: the step period must be > 0");
  if (!(std::isfinite(reacquire_s) && reacquire_s >= 0.0 && reacquire_s <= 3600.0))
    throw Error("innovation gate: the re-acquisition time must be in [0, 3600] s");
  InnovationGate g{false_alarm, static_cast<long>(std::ceil(reacquire_s / period_s - 1e-9)), nis_scale,
                   jump_factor, phase_slip};
  if (const std::string e = g.validate(); !e.empty()) throw Error("innovation gate: the " + e);
  return g;
}

Tracker::Tracker(const GpAdfModel& model, int threads, const InnovationGate& gate)
    : model_(model),
      ws_(model, threads),
      m_(Eigen::VectorXd::Zero(model.state_dim())),
      mn_(Eigen::VectorXd::Zero(model.state_dim())),
      P_(Eigen::MatrixXd::Identity(model.state_dim(), model.state_dim())),
      Pn_(Eigen::MatrixXd::Identity(model.state_dim(), model.state_dim())),
      mu_(Eigen::VectorXd::Ones(1)),
      jump_prev_(Eigen::VectorXd::Zero(model.obs_dim())),
      jump_prev_var_(Eigen::VectorXd::Zero(model.obs_dim())),
      jump_acc_(Eigen::VectorXd::Zero(model.obs_dim())),
      jump_acc_var_(Eigen::VectorXd::Zero(model.obs_dim())) {
  set_gate(gate);
  const RateModes& rm = model.rate_modes();
  if (rm.on()) {
    const Eigen::Index D = model.state_dim();
    const size_t M = static_cast<size_t>(rm.count);
    mj_.assign(M, m_);
    mnj_.assign(M, m_);
    mo_.assign(M, m_);
    Pj_.assign(M, P_);
    Pnj_.assign(M, P_);
    Po_.assign(M, P_);
    mu_.resize(rm.count);
    for (int j = 0; j < rm.count; ++j) mu_(j) = rm.initial[static_cast<size_t>(j)];
    cn_ = mu_;
    mo_mu_ = mu_;
    ll_ = Eigen::VectorXd::Zero(rm.count);
    wmix_ = Eigen::VectorXd::Zero(rm.count);
    m0_ = Eigen::VectorXd::Zero(D);
    d_ = Eigen::VectorXd::Zero(D);
    P0_ = Eigen::MatrixXd::Zero(D, D);
    mh_ = Eigen::VectorXd::Zero(model.obs_dim());
  }
}

void Tracker::set_gate(const InnovationGate& gate) {
  if (const std::string e = gate.validate(); !e.empty()) throw Error("tracker: the innovation gate's " + e);
  chi2_ = gate.on() ? chi_square_quantile_upper(gate.false_alarm, model_.obs_dim())
                    : std::numeric_limits<double>::infinity();
  gate_ = gate;
  open_ = forced_ = false;
  jump_z_ = gate.on() ? std::sqrt(chi_square_quantile_upper(gate.false_alarm, 1)) : 0.0;
  const int F = model_.obs_dim();
  const bool slip = gate.on() && gate.phase_slip > 0.0 && model_.phase_index() >= 0 && F >= 2 &&
                    model_.observation_step_limit().size() == F && !model_.rate_modes().on();
  chi2_perp_ = slip ? chi_square_quantile_upper(gate.false_alarm, F - 1) : 0.0;
  slip_ = PhaseSlip{};
  if (slip) {
    slip_.index = model_.phase_index();
    slip_.max_shift = gate.phase_slip;
  }
  in_jump_ = open_glitch_ = false;
}

bool Tracker::jump_test_on() const {
  return gate_.on() && gate_.jump_factor > 0.0 && model_.observation_step_limit().size() > 0;
}

bool Tracker::jumps_from(const Eigen::Ref<const Eigen::VectorXd>& pi, const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi,
                         const Eigen::VectorXd& ref, const Eigen::VectorXd& ref_var, long g, double factor) const {
  const Eigen::VectorXd& L = model_.observation_step_limit();
  const double steps = static_cast<double>(std::max<long>(1, g));
  bool far = false;  // every channel tested: the same work whatever the data
  for (Eigen::Index i = 0; i < L.size(); ++i) {
    const double bound = factor * steps * L(i) + jump_z_ * std::sqrt(std::max(0.0, Sigma_pi(i, i)) + ref_var(i));
    far = far || !(std::abs(pi(i) - ref(i)) <= bound);
  }
  return far;
}

bool Tracker::jump_test(long k, const Eigen::Ref<const Eigen::VectorXd>& pi,
                        const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi) {
  jump_reopened_ = false;
  if (!jump_test_on()) {
    jump_reopened_ = in_jump_;  // (set_gate clears in_jump_)
    in_jump_ = false;
    return false;
  }
  if (!jump_has_prev_) return false;
  // Where the pose lies: farther than the bound from the one received before it; within it of
  // the last accepted one (both tested every time: the same work whatever the data).
  const bool from_prev = jumps_from(pi, Sigma_pi, jump_prev_, jump_prev_var_, k - jump_prev_step_, gate_.jump_factor);
  const bool near_acc =
      jump_has_acc_ && !jumps_from(pi, Sigma_pi, jump_acc_, jump_acc_var_, k - last_accepted_, gate_.jump_factor);
  if (open_for(k)) {
    // An open gate takes the person wherever they are now: a jump in progress ends (the person
    // is elsewhere for good; a re-acquisition, whatever the NIS says). But a pose that jumped
    // away from the one received before it is still a glitch as the gate opens, unless it jumped
    // back to the last accepted one; one pose at most: the next is taken wherever it is.
    const bool glitch = from_prev && !(in_jump_ && near_acc) && !open_glitch_;
    jump_reopened_ = in_jump_ && !glitch;
    in_jump_ = open_glitch_ = glitch;
    return glitch;
  }
  open_glitch_ = false;
  if (!in_jump_)
    in_jump_ = from_prev;  // a jump starts
  else if (from_prev && near_acc)
    in_jump_ = false;  // it jumped back to where the person was: the glitch ended
  return in_jump_;
}

void Tracker::jump_after(long k, const StepResult& r, bool jump, const Eigen::Ref<const Eigen::VectorXd>& pi,
                         const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi) {
  if (!(r.ok() || r.code == StepCode::gated)) return;
  jump_prev_ = pi;
  jump_prev_var_ = Sigma_pi.diagonal().cwiseMax(0.0);
  jump_prev_step_ = k;
  jump_has_prev_ = true;
  if (r.ok()) {
    jump_acc_ = jump_prev_;
    jump_acc_var_ = jump_prev_var_;
    jump_has_acc_ = true;
  } else if (jump) {
    ++jumps_;
  }
}

bool Tracker::slip_allowed(long k, const Eigen::Ref<const Eigen::VectorXd>& pi,
                           const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi) const {
  if (slip_.index < 0) return false;
  // Only an unbroken chain: the previous observation received was taken, and this one is within
  // a plausible person's step of it (every channel tested: the same work whatever the data).
  const bool near = !jumps_from(pi, Sigma_pi, jump_prev_, jump_prev_var_, k - jump_prev_step_, kSlipStepFactor);
  return jump_has_prev_ && jump_prev_step_ == last_accepted_ && near;
}

double Tracker::threshold_for(long k) const {
  // The scale was measured on one-step predictions; an observation g steps after the previous
  // one (accepted, or gated by the innovation test: a gated burst stays at g = 1; a jump counts
  // as a dropout) is tested against g · scale · χ²_F (docs/filter.md "Gaps").
  const double g = static_cast<double>(std::max<long>(1, k - last_observed_));
  return g * gate_.nis_scale * chi2_;
}

bool Tracker::open_for(long k) const {
  const bool opens = gate_.reacquire_after > 0 && k - last_accepted_ > gate_.reacquire_after;
  return open_ || forced_ || opens;
}

void Tracker::gate_after(long k, const StepResult& r, double threshold, bool jump) {
  // A glitch the jump test gated is no sight of the person: for the gap of the next threshold it
  // counts as a dropout. One the innovation test gated counts as observed (a burst stays at g = 1).
  if (r.ok() || (r.code == StepCode::gated && !jump)) last_observed_ = k;
  if (r.code == StepCode::gated) {
    ++gated_;
    return;
  }
  if (!r.ok()) return;
  last_accepted_ = k;
  forced_ = false;
  if (r.phase_slip) {  // taken along the phase while shut: the gate stays armed
    ++slips_;
    return;
  }
  if (r.nis > threshold) {  // taken only because the gate was open (or opened now)
    if (!open_) ++reacquisitions_;
    open_ = true;
  } else {
    if (jump_reopened_ && !open_) ++reacquisitions_;  // the end of a jump by re-acquisition
    open_ = false;  // inside the gate again: re-armed
  }
}

StepResult Tracker::gated_update(long k, const Eigen::VectorXd& m_pred, const Eigen::MatrixXd& P_pred,
                                 const Eigen::Ref<const Eigen::VectorXd>& pi,
                                 const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi) {
  const bool jump = jump_test(k, pi, Sigma_pi);
  StepResult res;
  if (multi()) {
    res = update_modes(k, &m_pred == &mn_, jump, pi, Sigma_pi);
  } else {
    // Shut: gated above the threshold (a jump: always, the update still computed up to the
    // test). Open: taken, S inflated above it (filter::update's soften).
    constexpr double inf = std::numeric_limits<double>::infinity();
    const bool open = open_for(k);
    const double thr = threshold_for(k);
    PhaseSlip slip;  // off while open, in a jump, or when the chain of accepted observations broke
    if (!open && !jump && slip_allowed(k, pi, Sigma_pi)) {
      slip = slip_;
      slip.threshold = thr / chi2_ * chi2_perp_;  // g · nis_scale · χ²_{F−1}(1 − α)
    }
    res = filter::update(model_, ws_, m_pred, P_pred, pi, Sigma_pi, m_, P_, jump ? -1.0 : open ? inf : thr,
                         open ? thr : inf, slip);
    gate_after(k, res, thr, jump);
  }
  jump_after(k, res, jump, pi, Sigma_pi);
  return res;
}

void Tracker::reset(const Eigen::Ref<const Eigen::VectorXd>& m0, const Eigen::Ref<const Eigen::MatrixXd>& P0,
                    long step) {
  const Eigen::Index D = model_.state_dim();
  if (m0.size() != D || P0.rows() != D || P0.cols() != D)
    throw Error("tracker: the belief must be m (" + std::to_string(D) + ") and P (" + std::to_string(D) + "×" +
                std::to_string(D) + ")");
  m_ = m0;
  P_ = P0;
  if (multi()) {
    const RateModes& rm = model_.rate_modes();
    for (size_t u = 0; u < mj_.size(); ++u) {
      mj_[u] = m0;
      Pj_[u] = P0;
      mu_(static_cast<Eigen::Index>(u)) = rm.initial[u];
    }
  }
  step_ = step;
  predicted_ = false;
  prepared_ = false;
  last_accepted_ = last_observed_ = step;
  open_ = forced_ = false;
  jump_has_prev_ = jump_has_acc_ = in_jump_ = open_glitch_ = false;
}

MomentStatus Tracker::prepare() {
  if (!prepared_) {
    prepared_status_ = multi() ? predict_modes() : filter::predict(model_, ws_, m_, P_, mn_, Pn_);
    prepared_ = true;
  }
  return prepared_status_;
}

MomentStatus Tracker::predict_to(long k) {
  MomentStatus st;
  while (step_ < k) {
    st = prepare();
    if (!st.ok()) return st;  // the belief stays at the last step reached
    // The prediction becomes the belief: swapping the buffers moves no data and allocates nothing.
    m_.swap(mn_);
    P_.swap(Pn_);
    for (size_t u = 0; u < mj_.size(); ++u) {
      mj_[u].swap(mnj_[u]);
      Pj_[u].swap(Pnj_[u]);
    }
    if (multi()) mu_.swap(cn_);
    ++step_;
    predicted_ = true;
    prepared_ = false;
  }
  return st;
}

StepResult Tracker::update(const Eigen::Ref<const Eigen::VectorXd>& pi, const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi) {
  const Eigen::Index F = model_.obs_dim();
  if (pi.size() != F || Sigma_pi.rows() != F || Sigma_pi.cols() != F)
    throw Error("tracker: pi must have " + std::to_string(F) + " entries and Sigma_pi must be " + std::to_string(F) +
                "×" + std::to_string(F));
  StepResult res;
  if (!pi.allFinite() || !Sigma_pi.allFinite()) {  // as filter::step: nothing computed, belief kept
    res.code = StepCode::non_finite_observation;
    return res;
  }
  const MomentStatus predicted = prepare();
  if (!predicted.ok()) {
    res.code = StepCode::predict_failed;
    res.predict = predicted;
    return res;
  }
  // predict (above, or prepared earlier) then update: filter::step bit for bit.
  res = gated_update(step_ + 1, mn_, Pn_, pi, Sigma_pi);
  res.predict = predicted;
  res.out_of_support = res.out_of_support || predicted.any_out_of_support();
  if (res.ok()) {
    ++step_;
    predicted_ = false;
    prepared_ = false;
  } else if (res.code == StepCode::gated) {
    predict_to(step_ + 1);  // through it as through a dropout: the prepared prediction, no new MM
  }
  return res;
}

StepResult Tracker::observe(long k, const Eigen::Ref<const Eigen::VectorXd>& pi,
                            const Eigen::Ref<const Eigen::MatrixXd>& Sigma_pi) {
  const Eigen::Index F = model_.obs_dim();
  if (pi.size() != F || Sigma_pi.rows() != F || Sigma_pi.cols() != F)
    throw Error("tracker: pi must have " + std::to_string(F) + " entries and Sigma_pi must be " + std::to_string(F) +
                "×" + std::to_string(F));
  StepResult res;
  if (!can_observe(k)) {
    res.code = StepCode::stale_step;
    return res;
  }
  if (!pi.allFinite() || !Sigma_pi.allFinite()) {
    res.code = StepCode::non_finite_observation;
    return res;
  }
  if (k > step_) {
    const MomentStatus st = predict_to(k - 1);
    if (!st.ok()) {
      res.code = StepCode::predict_failed;
      res.predict = st;
      return res;
    }
    if (k > step_) return update(pi, Sigma_pi);
  }
  // k == step_ and the belief is that step's prediction: update it in place (gated: it stays
  // the prediction).
  res = gated_update(k, m_, P_, pi, Sigma_pi);
  if (res.ok()) {
    predicted_ = false;
    prepared_ = false;
  }
  return res;
}

MomentStatus Tracker::command(long k, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd) {
  const Eigen::Index Q = mean.size();
  if (sd.size() != Q || Q > m_.size())
    throw Error("tracker: the command's mean and sd must have the same size, at most the state's (" +
                std::to_string(m_.size()) + ")");
  const MomentStatus st = predict_to(k);
  mean = m_.head(Q);
  sd = P_.diagonal().head(Q).cwiseMax(0.0).cwiseSqrt();
  return st;
}

double Tracker::hold(double alpha, Eigen::Ref<Eigen::VectorXd> mean) {
  const Eigen::Index Q = mean.size();
  if (Q > m_.size())
    throw Error("tracker: the hold's mean has more entries than the state (" + std::to_string(m_.size()) + ")");
  if (alpha > 0.0 && !prepare().ok()) alpha = 0.0;
  alpha = alpha > 0.0 ? std::min(alpha, 1.0) : 0.0;
  if (alpha > 0.0)
    for (Eigen::Index i = 0; i < Q; ++i) mean(i) = m_(i) + alpha * (mn_(i) - m_(i));
  else
    mean = m_.head(Q);
  return alpha;
}

}  // namespace tandem::filter
