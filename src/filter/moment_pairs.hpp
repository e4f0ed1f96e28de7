#pragma once
// Private to libtandem: the geometry and the fused sums of one output pair (a, b) of the
// covariance part (MM4')–(MM6), and the order the pairs are handed out in. moment_matching.cpp
// (the mean part and shared length-scales) and pair_scheduler.cpp (the general pairs, on the
// caller and the worker thread) use them.
#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <type_traits>

#include "q_kernels.hpp"
#include "small_dense.hpp"
#include "tandem/core/assert.hpp"
#include "tandem/filter/moment_matching.hpp"
#include "tandem/gp/gp_model.hpp"

namespace tandem::filter::detail {

// Calls fn(std::integral_constant<int, KD>) with KD = D for the common small D ≤ 10, else
// KD = 0 (runtime loops, D ≤ kernels::kMaxRuntimeD). The same D always reaches the same KD.
template <typename Fn>
void with_kd(int D, Fn&& fn) {
  TANDEM_ASSERT(D >= 1 && D <= kernels::kMaxRuntimeD, "with_kd: the workspace's D is outside the kernels' range");
  switch (D) {
    case 1: fn(std::integral_constant<int, 1>{}); break;
    case 2: fn(std::integral_constant<int, 2>{}); break;
    case 3: fn(std::integral_constant<int, 3>{}); break;
    case 4: fn(std::integral_constant<int, 4>{}); break;
    case 5: fn(std::integral_constant<int, 5>{}); break;
    case 6: fn(std::integral_constant<int, 6>{}); break;
    case 7: fn(std::integral_constant<int, 7>{}); break;
    case 8: fn(std::integral_constant<int, 8>{}); break;
    case 9: fn(std::integral_constant<int, 9>{}); break;
    case 10: fn(std::integral_constant<int, 10>{}); break;  // the YuMi style-state model
    default: fn(std::integral_constant<int, 0>{}); break;
  }
}

// A = I + diag(s) Σ diag(s) into `out` (D×D), factored in place. False when not PD.
template <typename Mat, typename Vec>
bool factor_scaled(const Mat& Sig, const Vec& s, Mat& out) {
  const int D = static_cast<int>(Sig.rows());
  dense::scaled_plus_identity(D, Sig.data(), s.data(), out.data());
  return dense::chol(D, out.data());
}

// Geometry of the pair (a, b) into the scratch sc, with the log-amplitude `log_amp` added to
// every exponent (split as half into f and half into g). T = Λ_a⁻¹+Λ_b⁻¹, B = I + T^½ΣT^½,
// w_a = Λ_a⁻¹T^{-½}, w_b = Λ_b⁻¹T^{-½}, h = (Λ_a+Λ_b)⁻¹ (diagonal). Exponent_ij =
// f_i + g_j + ν_iᵀ G ν_j ≤ log-prefactor, with G = h − w_a B⁻¹ w_b,
//   f_i = −½ ν_iᵀ(h + w_a B⁻¹ w_a)ν_i + lp/2,  g_j = −½ ν_jᵀ(h + w_b B⁻¹ w_b)ν_j + lp/2,
// i.e. −½ r_ijᵀ(Λ_a+Λ_b)⁻¹r_ij − ½ d_ijᵀ(C_ab+Σ)⁻¹d_ij of (MM4') expanded; lp = log_amp −
// ½log|B|. Returns lp, or NaN when B is not PD.
template <int KD>
double pair_geometry(const gp::GpModel& model, const Eigen::MatrixXd& Sig, const Eigen::MatrixXd& nu,
                     PairScratch& sc, int a, int b, double log_amp) {
  const auto& le = model.hyper().log_ell;
  const int D = model.d(), N = model.n();
  for (int d = 0; d < D; ++d) {
    const double la = std::exp(-2.0 * le(a, d)), lb = std::exp(-2.0 * le(b, d));  // Λ⁻¹
    const double T = la + lb, st = std::sqrt(T);
    sc.t(d) = st;
    sc.h(d) = la * lb / T;
    sc.wa(d) = la / st;
    sc.wb(d) = lb / st;
  }
  if (!factor_scaled(Sig, sc.t, sc.B)) return std::numeric_limits<double>::quiet_NaN();
  const double lp = log_amp - dense::half_logdet(D, sc.B.data());
  dense::inverse(D, sc.B.data(), sc.G.data(), sc.Binv.data());
  dense::pair_forms(D, sc.h.data(), sc.wa.data(), sc.wb.data(), sc.Binv.data(), sc.G.data(), sc.Ha.data(),
                    sc.Hb.data());
  kernels::quad_rows<KD>(N, D, nu.data(), sc.Ha.data(), -0.5, 0.5 * lp, sc.f.data());
  if (a != b) kernels::quad_rows<KD>(N, D, nu.data(), sc.Hb.data(), -0.5, 0.5 * lp, sc.g.data());
  kernels::times_small<KD>(N, D, nu.data(), sc.G.data(), sc.P.data());
  return lp;
}

// β_aᵀQ^{ab}β_b into *val (and tr(K̃_a⁻¹Q^{aa}) into *tr when a = b), *ok = 1 when B_ab was PD
// (else 0 and nothing else written). Returns false when `stop()` abandoned the pair (kernels).
template <class Stop = kernels::NoStop>
bool compute_pair(const gp::GpModel& model, const Eigen::MatrixXd& Sig, const Eigen::MatrixXd& nu,
                  PairScratch& sc, int a, int b, double* val, double* tr, signed char* ok, Stop stop = {}) {
  const int D = model.d(), N = model.n();
  bool done = true;
  with_kd(D, [&](auto kd) {
    constexpr int KD = decltype(kd)::value;
    const double log_amp = 2.0 * (model.hyper().log_sf(a) + model.hyper().log_sf(b));
    const double lp = pair_geometry<KD>(model, Sig, nu, sc, a, b, log_amp);
    if (std::isnan(lp)) {
      *ok = 0;
      return;
    }
    *ok = 1;
    if (stop()) {
      done = false;
    } else if (a != b) {
      done = kernels::offdiag<KD>(N, D, nu.data(), sc.P.data(), sc.f.data(), sc.g.data(), lp,
                                  model.beta().col(a).data(), model.beta().col(b).data(), val, stop);
    } else {
      done = kernels::diag<KD>(N, D, nu.data(), sc.P.data(), sc.f.data(), lp, model.beta().col(a).data(),
                               model.inv_gram(a).data(), val, tr, stop);
    }
  });
  return done;
}

// The output pairs of the covariance part, in the order they are handed out: the
// E(E−1)/2 off-diagonal pairs (N² entries each) first, then the E diagonal ones (N(N+1)/2),
// so that the last pairs claimed are the cheap ones.
inline void pair_of_index(int p, int E, int* a, int* b) {
  const int off = E * (E - 1) / 2;
  if (p >= off) {
    *a = *b = p - off;
    return;
  }
  int r = 0;
  while (p >= E - 1 - r) p -= E - 1 - r, ++r;  // row r has E − 1 − r pairs (r, r+1 … E−1)
  *a = r;
  *b = r + 1 + p;
  TANDEM_ASSERT(0 <= *a && *a < *b && *b < E, "pair_of_index: pair index outside [0, E(E+1)/2)");
}

}  // namespace tandem::filter::detail
