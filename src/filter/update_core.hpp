// The GP-ADF measurement update (U1)–(U5) and its progressive form (gp_adf.hpp,
// ProgressiveUpdate), written over a moments callable so that the same code serves the GP h
// (gp_adf.cpp) and, in test/filter/test_progressive_update.cpp, an exactly linear h whose
// progressive update must equal the single one. Internal header (not installed).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

#include "small_dense.hpp"
#include "tandem/core/assert.hpp"
#include "tandem/filter/gp_adf.hpp"

namespace tandem::filter::detail {

template <typename Mat>
void symmetrise(Mat& A) {
  for (Eigen::Index j = 0; j < A.cols(); ++j)
    for (Eigen::Index i = 0; i < j; ++i) A(i, j) = A(j, i) = 0.5 * (A(i, j) + A(j, i));
}

// A square and exactly symmetric (a NaN entry matching a NaN: symmetrise copies one value to
// both places). For TANDEM_ASSERT after symmetrise().
template <typename Mat>
bool exactly_symmetric(const Mat& A) {
  if (A.rows() != A.cols()) return false;
  for (Eigen::Index j = 0; j < A.cols(); ++j)
    for (Eigen::Index i = 0; i < j; ++i)
      if (!(A(i, j) == A(j, i) || (std::isnan(A(i, j)) && std::isnan(A(j, i))))) return false;
  return true;
}

// Cholesky factor of ws.S into ws.Ls, with the jitter ladder of §11.1 / §11.6 (the jitter used
// goes to `jitter`). False when S is not PD even with the largest jitter.
template <class WS>
bool factor_innovation(WS& ws, int F, double& jitter) {
  jitter = 0.0;
  ws.Ls = ws.S;
  bool s_ok = dense::chol(F, ws.Ls.data());
  if (!s_ok) {
    const double base = std::abs(ws.S.diagonal().mean()) > 0.0 ? std::abs(ws.S.diagonal().mean()) : 1.0;
    for (double eps = 1e-10; eps < 2e-6 && !s_ok; eps *= 10.0) {
      ws.S.diagonal().array() += eps * base - jitter;
      jitter = eps * base;
      ws.Ls = ws.S;
      s_ok = dense::chol(F, ws.Ls.data());
    }
  }
  return s_ok;
}

// (U3) at the current ws.mh and the factor ws.Ls of S: r = π − m_h, wr = L⁻¹r.
template <class WS, class Pi>
void innovation(WS& ws, int F, const Pi& pi) {
  for (int i = 0; i < F; ++i) ws.r(i) = pi(i) - ws.mh(i);
  ws.wr = ws.r;
  dense::solve_lower(F, ws.Ls.data(), 1, ws.wr.data(), F);
}

// log N(π; m_h, S) from wr and the factor ws.Ls.
template <class WS>
double innovation_log_likelihood(const WS& ws, int F) {
  constexpr double kLog2Pi = 1.8378770664093454836;
  return -0.5 * dense::sumsq(F, ws.wr.data()) - dense::half_logdet(F, ws.Ls.data()) - 0.5 * F * kLog2Pi;
}

// The phase-slip test (PhaseSlip) at the current ws.mh, ws.Cxh, ws.Pp, the factor ws.Ls of S and
// the whitened innovation ws.wr: res.slip_shift = δ, res.slip_nis = NIS⊥ and the phase error's
// maximum-likelihood variance res.slip_var = max(0, δ² − 1/uᵀu) (the along-phase part of the
// innovation, w_∥ = uᵀw/|u|, has variance 1 + q uᵀu); uses ws.r as scratch (innovation()
// rewrites it). The same work whatever the data.
template <class WS>
void phase_slip_test(WS& ws, int F, const PhaseSlip& slip, StepResult& res) {
  const int s = slip.index;
  const double vs = ws.Pp(s, s);
  for (int i = 0; i < F; ++i) ws.r(i) = vs > 0.0 ? ws.Cxh(s, i) / vs : 0.0;  // b = Cov[π, s] / Var[s]
  dense::solve_lower(F, ws.Ls.data(), 1, ws.r.data(), F);                     // u = L⁻¹ b
  double uu = 0.0, uw = 0.0;
  for (int i = 0; i < F; ++i) {
    uu += ws.r(i) * ws.r(i);
    uw += ws.r(i) * ws.wr(i);
  }
  if (uu > 0.0 && std::isfinite(uu) && std::isfinite(uw)) {
    res.slip_shift = uw / uu;
    res.slip_nis = std::max(0.0, res.nis - uw * res.slip_shift);
    res.slip_var = std::max(0.0, res.slip_shift * res.slip_shift - 1.0 / uu);
  }
}

// A phase slip taken: the prediction widened along the phase's regression line through the
// state, ξ' = ξ + v e with v = P_{·s} / P_ss and e ~ N(0, q), q = res.slip_var, linearised
// through h by the slope b = Cov[π, s] / Var[s] = H v: P_p += q v vᵀ, C_xh += q v bᵀ,
// S += q b bᵀ (the joints move with the phase). Then S is factored again and the innovation
// whitened with it. False when S is no longer PD. ws.mk and ws.r are scratch (v and b).
template <class WS, class Pi>
bool widen_along_phase(WS& ws, int F, int D, int s, double q, const Pi& pi, double& jitter) {
  const double vs = ws.Pp(s, s);
  for (int i = 0; i < F; ++i) ws.r(i) = ws.Cxh(s, i) / vs;  // b
  for (int j = 0; j < D; ++j) ws.mk(j) = ws.Pp(j, s) / vs;   // v
  for (int b = 0; b < D; ++b)
    for (int a = 0; a < D; ++a) ws.Pp(a, b) += q * ws.mk(a) * ws.mk(b);
  for (int i = 0; i < F; ++i)
    for (int j = 0; j < D; ++j) ws.Cxh(j, i) += q * ws.mk(j) * ws.r(i);
  for (int j = 0; j < F; ++j)
    for (int i = 0; i < F; ++i) ws.S(i, j) += q * ws.r(i) * ws.r(j);
  symmetrise(ws.S);
  symmetrise(ws.Pp);
  double jit = 0.0;
  if (!factor_innovation(ws, F, jit)) return false;
  jitter = std::max(jitter, jit);
  innovation(ws, F, pi);
  return true;
}

// (U3)–(U5) in the gpf.m form at the belief (m_in, P_in) with ws.mh, ws.Cxh and the factor
// ws.Ls of S: innovation(), B = L⁻¹C_xhᵀ, m_k = m_in + Bᵀwr, P_k = P_in − BᵀB into ws.mk,
// ws.Pk. False when P_k fails its Cholesky check (which an infinite variance can pass) or m_k
// or P_k is not finite.
template <class WS, class Pi>
bool correct(WS& ws, int F, int D, const Pi& pi, const double* m_in, const double* P_in) {
  innovation(ws, F, pi);
  for (int j = 0; j < D; ++j)
    for (int i = 0; i < F; ++i) ws.B(i, j) = ws.Cxh(j, i);
  dense::solve_lower(F, ws.Ls.data(), D, ws.B.data(), F);
  dense::add_atx(F, D, ws.B.data(), ws.wr.data(), m_in, ws.mk.data());
  dense::sub_ata(F, D, ws.B.data(), P_in, ws.Pk.data());
  symmetrise(ws.Pk);
  TANDEM_ASSERT(exactly_symmetric(ws.Pk), "correct: P_k not symmetric after symmetrise");
  ws.Lp = ws.Pk;
  return dense::chol(D, ws.Lp.data()) && ws.mk.allFinite() && ws.Pk.allFinite();
}

// The update from the prediction in ws.mp, ws.Pp (π, Σ_π already checked finite, sizes
// checked). `mm(m, P)` computes (ws.mh, ws.Sh with h's noise, ws.Cxh) at N(m, P) and returns
// its MomentStatus; `noise(i)` is h's noise variance σ_n,i² (the part of S_h that a sub-update
// scales with Σ_π). opt off (or n = 1 by its rule): the plain update, the arithmetic of the
// original filter::update unchanged. `gate`: the innovation gate's threshold on the normalised
// innovation squared rᵀS⁻¹r at the prediction (res.nis); above it the result is
// StepCode::gated and m_out, P_out are untouched (+∞: no gate). `soften`: above it (the gate
// open for a re-acquisition) S is inflated by γ = NIS / soften, so the observation counts as one
// at the threshold and the correction C (γS)⁻¹ r shrinks as the innovation grows (+∞: never).
// `slip` (PhaseSlip, off by default): an observation above `gate` whose innovation lies along
// the phase is taken (res.phase_slip) from the prediction widened along the phase by the phase
// error's variance (widen_along_phase), as one plain update (no sub-updates); should its NIS under
// the widened S still exceed the gate, S is inflated to put it there.
template <class WS, class Moments, class Noise, class Pi, class Sig, class MOut, class POut>
StepResult update_core(WS& ws, int F, int D, Moments&& mm, Noise&& noise, const Pi& pi, const Sig& Sigma_pi,
                       const ProgressiveUpdate& opt, MOut& m_out, POut& P_out,
                       double gate = std::numeric_limits<double>::infinity(),
                       double soften = std::numeric_limits<double>::infinity(), const PhaseSlip& slip = PhaseSlip{}) {
  TANDEM_ASSERT(ws.mp.size() == D && ws.Pp.rows() == D && ws.Pp.cols() == D && ws.mk.size() == D &&
                    ws.Pk.rows() == D && ws.S.rows() == F && ws.S.cols() == F && ws.Cxh.rows() == D &&
                    ws.Cxh.cols() == F && ws.B.rows() == F && ws.B.cols() == D,
                "update_core: the workspace was not sized for (D, F) (the boundary's fits() check passed)");
  StepResult res;
  ws.sub_updates = 1;
  // (U1)–(U2)
  res.update = mm(ws.mp, ws.Pp);
  res.out_of_support = res.update.any_out_of_support();
  if (!res.update.ok()) {
    res.code = StepCode::update_failed;
    return res;
  }
  for (Eigen::Index j = 0; j < F; ++j)
    for (Eigen::Index i = 0; i < F; ++i) ws.S(i, j) = ws.Sh(i, j) + Sigma_pi(i, j);
  symmetrise(ws.S);
  if (!factor_innovation(ws, F, res.jitter)) {
    res.code = StepCode::innovation_not_pd;
    return res;
  }
  // The gate: rᵀS⁻¹r = |L⁻¹r|² under the filter's own predicted observation covariance.
  innovation(ws, F, pi);
  res.nis = dense::sumsq(F, ws.wr.data());
  if (slip.on()) {
    phase_slip_test(ws, F, slip, res);
    res.phase_slip = gate > 0.0 && res.nis > gate && res.slip_nis <= slip.threshold && std::abs(res.slip_shift) <= slip.max_shift;
  }
  if (res.nis > gate && !res.phase_slip) {
    res.code = StepCode::gated;
    res.log_likelihood = innovation_log_likelihood(ws, F);
    return res;
  }
  if (res.phase_slip) {
    if (!widen_along_phase(ws, F, D, slip.index, res.slip_var, pi, res.jitter)) {
      res.code = StepCode::innovation_not_pd;
      return res;
    }
    const double widened = dense::sumsq(F, ws.wr.data());
    if (widened > gate) {  // still outside: taken as one at the gate
      res.inflation = widened / gate;
      ws.S *= res.inflation;
      ws.Ls *= std::sqrt(res.inflation);
    }
  } else if (res.nis > soften) {  // S ← γS: the factor scales by √γ (one plain update, below)
    res.inflation = res.nis / soften;
    ws.S *= res.inflation;
    ws.Ls *= std::sqrt(res.inflation);
  }
  int n = 1;
  if (opt.on() && res.inflation == 1.0 && !res.phase_slip) {
    double q = 0.0;
    for (int i = 0; i < F; ++i) {
      const double R = noise(i) + Sigma_pi(i, i);
      if (R > 0.0) q = std::max(q, ws.S(i, i) / R);
    }
    const double want = std::ceil(q / opt.ratio);
    n = want >= double(opt.max_steps) ? opt.max_steps : std::max(1, static_cast<int>(want));
  }
  TANDEM_ASSERT(n >= 1 && n <= 64, "update_core: sub-updates outside [1, 64] (ProgressiveUpdate::validate)");
  if (n == 1) {
    if (!correct(ws, F, D, pi, ws.mp.data(), ws.Pp.data())) {
      res.code = StepCode::posterior_not_pd;
      return res;
    }
    res.log_likelihood = innovation_log_likelihood(ws, F);
    m_out = ws.mk;
    P_out = ws.Pk;
    return res;
  }
  // The plain update's predicted innovation, kept for the caller (gating, NIS, diagnostics).
  innovation(ws, F, pi);
  res.log_likelihood = innovation_log_likelihood(ws, F);
  const double jitter0 = res.jitter;
  ws.mh0 = ws.mh;
  ws.S0 = ws.S;
  ws.Ls0 = ws.Ls;
  ws.wr0 = ws.wr;
  ws.Cxh0 = ws.Cxh;
  ws.mi = ws.mp;
  ws.Pi = ws.Pp;
  const double dn = double(n);
  for (int s = 0; s < n; ++s) {
    if (s > 0) {
      const MomentStatus st = mm(ws.mi, ws.Pi);
      res.out_of_support = res.out_of_support || st.any_out_of_support();
      if (!st.ok()) {
        res.update = st;
        res.code = StepCode::update_failed;
        return res;
      }
    }
    for (Eigen::Index j = 0; j < F; ++j)
      for (Eigen::Index i = 0; i < F; ++i)
        ws.S(i, j) = ws.Sh(i, j) + dn * Sigma_pi(i, j) + (i == j ? (dn - 1.0) * noise(static_cast<int>(i)) : 0.0);
    symmetrise(ws.S);
    double jit = 0.0;
    if (!factor_innovation(ws, F, jit)) {
      res.code = StepCode::innovation_not_pd;
      return res;
    }
    if (!correct(ws, F, D, pi, ws.mi.data(), ws.Pi.data())) {
      res.code = StepCode::posterior_not_pd;
      return res;
    }
    ws.mi = ws.mk;
    ws.Pi = ws.Pk;
  }
  ws.sub_updates = n;
  ws.mh = ws.mh0;
  ws.S = ws.S0;
  ws.Ls = ws.Ls0;
  ws.wr = ws.wr0;
  ws.Cxh = ws.Cxh0;
  res.jitter = jitter0;
  m_out = ws.mk;
  P_out = ws.Pk;
  return res;
}

}  // namespace tandem::filter::detail
