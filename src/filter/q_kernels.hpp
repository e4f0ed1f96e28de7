#pragma once
// Private to libtandem: the fused (MM4')–(MM6) reductions. Each entry of
//   Q_ij = exp(min(f_i + g_j + Σ_d P_{i,d} ν_{j,d}, cap))
// is formed and consumed in one pass over j (vectorised, width simd::kWidth), row by row;
// the N×N matrix is never stored. Arrays are column-major: ν and P are N×D with column d at
// [d·N, (d+1)·N). KD is the input dimension at compile time (0: runtime D); every KD performs
// the same operations in the same order, so results do not depend on it.
#include "simd.hpp"

namespace tandem::filter::kernels {

using simd::V;

// Exponent of Q_ij for j ∈ [j, j+W) (lanes outside `m` read as 0 from ν and g).
// Two interleaved partial sums (even d starting from f_i, odd d from g_j) halve the dependency
// chain; with f_i and g_j as the sums' starting values the exponent costs D FMAs and one add.
template <int KD, bool Masked>
inline V exponent(int N, int D, const double* nu, const V* p, V fi, const double* g, int j, simd::Mask m) {
  auto ld = [&](const double* q) { return Masked ? simd::load(q, m) : simd::load(q); };
  const int DD = KD > 0 ? KD : D;
  if (DD == 1) return simd::fma(p[0], ld(nu + j), simd::add(ld(g + j), fi));
  V e0 = simd::fma(p[0], ld(nu + j), fi);
  V e1 = simd::fma(p[1], ld(nu + static_cast<long>(N) + j), ld(g + j));
  for (int d = 2; d + 1 < DD; d += 2) {
    e0 = simd::fma(p[d], ld(nu + static_cast<long>(d) * N + j), e0);
    e1 = simd::fma(p[d + 1], ld(nu + static_cast<long>(d + 1) * N + j), e1);
  }
  if (DD % 2 == 1) e0 = simd::fma(p[DD - 1], ld(nu + static_cast<long>(DD - 1) * N + j), e0);
  return simd::add(e0, e1);
}

// exp(min(e, cap)): the cap (the pair's log-prefactor, an upper bound of every exponent that
// only rounding can exceed) is first lowered to exp's own upper clamp, so one min does both.
inline V capped_exp(V e, V vcap) { return simd::exp_le_hi(simd::min(e, vcap)); }
inline V cap_vector(double cap) { return simd::set1(cap < simd::expc::hi ? cap : simd::expc::hi); }

constexpr int kMaxRuntimeD = 64;  // moments() checks D ≤ this for the kernels' register file

template <int KD>
inline void load_row(int N, int D, const double* P, int i, V* p) {
  const int DD = KD > 0 ? KD : D;
  for (int d = 0; d < DD; ++d) p[d] = simd::set1(P[static_cast<long>(d) * N + i]);
}

/// Never abandons a kernel (the default `stop` of offdiag and diag).
struct NoStop {
  bool operator()() const { return false; }
};

/// Σ_ij β_a,i Q_ij β_b,j over all i, j (a ≠ b) into *out. Every 4 rows `stop()` is asked
/// whether to abandon the pair (returns false, *out untouched); the rows are summed in the same
/// order whatever `stop` is, so a completed call gives the same bits.
template <int KD, class Stop = NoStop>
bool offdiag(int N, int D, const double* nu, const double* P, const double* f, const double* g,
             double cap, const double* ba, const double* bb, double* out, Stop stop = {}) {
  constexpr int W = simd::kWidth;
  V p[KD > 0 ? KD : kMaxRuntimeD];
  const V vcap = cap_vector(cap);
  V tot = simd::zero();
  const int full = N - N % W;
  const simd::Mask tail = simd::first(N % W > 0 ? N % W : 1);
  for (int i = 0; i < N; ++i) {
    if ((i & 3) == 3 && stop()) return false;
    load_row<KD>(N, D, P, i, p);
    const V vfi = simd::set1(f[i]);
    V acc = simd::zero();
    int j = 0;
    for (; j < full; j += W) {
      const V q = capped_exp(exponent<KD, false>(N, D, nu, p, vfi, g, j, tail), vcap);
      acc = simd::fma(q, simd::load(bb + j), acc);
    }
    if (j < N) {
      const V q = capped_exp(exponent<KD, true>(N, D, nu, p, vfi, g, j, tail), vcap);
      acc = simd::fma(q, simd::load(bb + j, tail), acc);
    }
    tot = simd::fma(simd::set1(ba[i]), acc, tot);
  }
  *out = simd::hsum(tot);
  return true;
}

/// Symmetric pair (a = b, g = f): *bqb = βᵀQβ and *tr = Σ_ij K̃⁻¹_ij Q_ij, from j ≥ i only.
/// `iK` is the symmetric N×N K̃⁻¹ (column i read as row i). `stop`: as for offdiag.
template <int KD, class Stop = NoStop>
bool diag(int N, int D, const double* nu, const double* P, const double* f, double cap,
          const double* b, const double* iK, double* bqb, double* tr, Stop stop = {}) {
  constexpr int W = simd::kWidth;
  V p[KD > 0 ? KD : kMaxRuntimeD];
  const V vcap = cap_vector(cap);
  V tot = simd::zero(), ttot = simd::zero();
  double dsum = 0.0, dtr = 0.0;
  for (int i = 0; i < N; ++i) {
    if ((i & 3) == 3 && stop()) return false;
    load_row<KD>(N, D, P, i, p);
    const V vfi = simd::set1(f[i]);
    const double* iKi = iK + static_cast<long>(i) * N;
    V acc = simd::zero(), tacc = simd::zero();
    int j = i;
    {  // first block: lane 0 is the diagonal entry, weight 1; the others weight 2 (below)
      const int left = N - j;
      const simd::Mask m = simd::first(left < W ? left : (W > 1 ? W - 1 : 1));
      const bool masked = left < W;
      V q = masked ? capped_exp(exponent<KD, true>(N, D, nu, p, vfi, f, j, m), vcap)
                   : capped_exp(exponent<KD, false>(N, D, nu, p, vfi, f, j, m), vcap);
      const double qii = simd::lane0(q);
      dsum += b[i] * b[i] * qii;
      dtr += iKi[i] * qii;
#if defined(TANDEM_SIMD_AVX512)
      const simd::Mask keep = static_cast<simd::Mask>((masked ? m : 0xFF) & 0xFE);
      q = simd::zero_lanes(q, keep);
      acc = simd::fma(q, simd::load(b + j, keep), acc);
      tacc = simd::fma(q, simd::load(iKi + j, keep), tacc);
#elif defined(TANDEM_SIMD_AVX2)
      const simd::Mask keep = _mm256_andnot_si256(_mm256_setr_epi64x(-1, 0, 0, 0),
                                                  masked ? m : _mm256_set1_epi64x(-1));
      q = simd::zero_lanes(q, keep);
      acc = simd::fma(q, simd::load(b + j, keep), acc);
      tacc = simd::fma(q, simd::load(iKi + j, keep), tacc);
#else
      (void)masked;
#endif
      j += W;
    }
    const int full = j + (N - j > 0 ? (N - j) - (N - j) % W : 0);
    for (; j < full; j += W) {
      const V q = capped_exp(exponent<KD, false>(N, D, nu, p, vfi, f, j, simd::first(1)), vcap);
      acc = simd::fma(q, simd::load(b + j), acc);
      tacc = simd::fma(q, simd::load(iKi + j), tacc);
    }
    if (j < N) {
      const simd::Mask m = simd::first(N - j);
      const V q = capped_exp(exponent<KD, true>(N, D, nu, p, vfi, f, j, m), vcap);
      acc = simd::fma(q, simd::load(b + j, m), acc);
      tacc = simd::fma(q, simd::load(iKi + j, m), tacc);
    }
    tot = simd::fma(simd::set1(b[i]), acc, tot);
    ttot = simd::add(ttot, tacc);
  }
  *bqb = dsum + 2.0 * simd::hsum(tot);
  *tr = dtr + 2.0 * simd::hsum(ttot);
  return true;
}

/// Row i of the symmetric Q (g = f) for j ∈ [i, N) into qrow[j] (shared-geometry path).
template <int KD>
void sym_row(int N, int D, const double* nu, const double* P, const double* f, double cap, int i,
             double* qrow) {
  constexpr int W = simd::kWidth;
  V p[KD > 0 ? KD : kMaxRuntimeD];
  load_row<KD>(N, D, P, i, p);
  const V vcap = cap_vector(cap);
  const V vfi = simd::set1(f[i]);
  int j = i;
  for (; j + W <= N; j += W)
    simd::store(qrow + j, capped_exp(exponent<KD, false>(N, D, nu, p, vfi, f, j, simd::first(1)), vcap));
  if (j < N) {
    const simd::Mask m = simd::first(N - j);
    simd::store(qrow + j, capped_exp(exponent<KD, true>(N, D, nu, p, vfi, f, j, m), vcap), m);
  }
}

/// Σ_{j ∈ [j0, N)} x_j y_j, vectorised (fixed order).
inline double dot(int N, int j0, const double* x, const double* y) {
  constexpr int W = simd::kWidth;
  V acc = simd::zero();
  int j = j0;
  for (; j + W <= N; j += W) acc = simd::fma(simd::load(x + j), simd::load(y + j), acc);
  if (j < N) {
    const simd::Mask m = simd::first(N - j);
    acc = simd::fma(simd::load(x + j, m), simd::load(y + j, m), acc);
  }
  return simd::hsum(acc);
}

/// out_i = add + scale · ν_iᵀ H ν_i for i < N, H D×D column-major and symmetric: only its upper
/// triangle is read, ν_iᵀHν_i = 2 Σ_c ν_c (½H_cc ν_c + Σ_{d>c} H_cd ν_d), D(D+3)/2 FMAs per
/// point instead of D(D+1).
template <int KD>
void quad_rows(int N, int D, const double* nu, const double* H, double scale, double add, double* out) {
  constexpr int W = simd::kWidth;
  const int DD = KD > 0 ? KD : D;
  int i = 0;
  auto block = [&](int i0, bool masked, simd::Mask m) {
    auto ld = [&](int d) {
      const double* col = nu + static_cast<long>(d) * N + i0;
      return masked ? simd::load(col, m) : simd::load(col);
    };
    V acc = simd::zero();
    for (int c = 0; c < DD; ++c) {
      const V vc = ld(c);
      V y = simd::mul(simd::set1(0.5 * H[c * DD + c]), vc);
      for (int d = c + 1; d < DD; ++d) y = simd::fma(simd::set1(H[d * DD + c]), ld(d), y);
      acc = simd::fma(vc, y, acc);
    }
    const V r = simd::fma(simd::set1(2.0 * scale), acc, simd::set1(add));
    if (masked)
      simd::store(out + i0, r, m);
    else
      simd::store(out + i0, r);
  };
  for (; i + W <= N; i += W) block(i, false, simd::first(1));
  if (i < N) block(i, true, simd::first(N - i));
}

/// P = ν G (N×D times D×D, column-major).
template <int KD>
void times_small(int N, int D, const double* nu, const double* G, double* P) {
  constexpr int W = simd::kWidth;
  const int DD = KD > 0 ? KD : D;
  int i = 0;
  auto block = [&](int i0, bool masked, simd::Mask m) {
    for (int c = 0; c < DD; ++c) {
      V y = simd::zero();
      for (int d = 0; d < DD; ++d) {
        const double* col = nu + static_cast<long>(d) * N + i0;
        y = simd::fma(simd::set1(G[c * DD + d]), masked ? simd::load(col, m) : simd::load(col), y);
      }
      if (masked)
        simd::store(P + static_cast<long>(c) * N + i0, y, m);
      else
        simd::store(P + static_cast<long>(c) * N + i0, y);
    }
  };
  for (; i + W <= N; i += W) block(i, false, simd::first(1));
  if (i < N) block(i, true, simd::first(N - i));
}

}  // namespace tandem::filter::kernels
