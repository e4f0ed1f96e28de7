#pragma once
// Private to libtandem: a small SIMD layer for the moment-matching kernels and a vectorised
// exp exact to double precision. The widest instruction set the library is compiled for is
// chosen at compile time (AVX-512F+DQ, else AVX2+FMA, else portable scalar code).
//
// exp on AVX-512: Tang's table-driven method with a 16-entry table in registers (see
// exp_le_hi below). On AVX2: x = k·ln2 + r with k = round(x·log₂e) (by adding 1.5·2⁵²) and
// |r| ≤ ½ln2 (Cody–Waite reduction with the fdlibm split ln2 = ln2_hi + ln2_lo, ln2_hi having
// 21 trailing zero bits so k·ln2_hi is exact for |k| < 2¹¹), e^r by its Taylor polynomial of
// degree 13 (truncation < 5e-18 relative on the interval; Estrin for the high terms, Horner
// for the last four), then the scaling by two exact multiplications by 2^⌊k/2⌋ and
// 2^(k−⌊k/2⌋). Measured error against std::exp: test/filter/test_vexp.cpp (≤ 1 ulp).
// Arguments are clamped to [−746, 710] (exp = 0 resp. +∞ beyond), NaN propagates.
#include <cmath>
#include <cstdint>

#if defined(__AVX512F__) && defined(__AVX512DQ__)
#include <immintrin.h>
#define TANDEM_SIMD_AVX512 1
#elif defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>
#define TANDEM_SIMD_AVX2 1
#endif

namespace tandem::filter::simd {

namespace expc {
constexpr double log2e = 1.4426950408889634074;
constexpr double ln2_hi = 6.93147180369123816490e-01;  // 0x3fe62e42fee00000
constexpr double ln2_lo = 1.90821492927058770002e-10;  // 0x3dea39ef35793c76
constexpr double lo = -746.0, hi = 710.0;
// 1/k!, k = 13 … 2
constexpr double c13 = 1.0 / 6227020800.0, c12 = 1.0 / 479001600.0, c11 = 1.0 / 39916800.0,
                 c10 = 1.0 / 3628800.0, c9 = 1.0 / 362880.0, c8 = 1.0 / 40320.0, c7 = 1.0 / 5040.0,
                 c6 = 1.0 / 720.0, c5 = 1.0 / 120.0, c4 = 1.0 / 24.0, c3 = 1.0 / 6.0, c2 = 0.5;
}  // namespace expc

// Tang's method (AVX-512 exp below): 2^(j/16) = t[j]·(1 + c[j]) with t[j]
// the double nearest to 2^(j/16) and c[j] the relative remainder rounded to double (computed
// in 60-digit decimal arithmetic).
namespace tang {
constexpr double t[16] = {0x1.0000000000000p+0, 0x1.0b5586cf9890fp+0, 0x1.172b83c7d517bp+0,
                          0x1.2387a6e756238p+0, 0x1.306fe0a31b715p+0, 0x1.3dea64c123422p+0,
                          0x1.4bfdad5362a27p+0, 0x1.5ab07dd485429p+0, 0x1.6a09e667f3bcdp+0,
                          0x1.7a11473eb0187p+0, 0x1.8ace5422aa0dbp+0, 0x1.9c49182a3f090p+0,
                          0x1.ae89f995ad3adp+0, 0x1.c199bdd85529cp+0, 0x1.d5818dcfba487p+0,
                          0x1.ea4afa2a490dap+0};
constexpr double c[16] = {0x0.0p+0, 0x1.79aa65d837b6dp-54, -0x1.01b15eaa59348p-55,
                          0x1.68efde3a8a894p-54, 0x1.34d754db0abb6p-55, 0x1.59f48a72a4c6dp-55,
                          0x1.690cebb7aafb0p-56, 0x1.063e1e21c5409p-54, -0x1.3b3efbf5e2228p-54,
                          -0x1.b32dcb94da51dp-56, 0x1.db72fc1f0eab4p-55, 0x1.1affc2b91ce27p-56,
                          0x1.c1a7792cb3387p-55, 0x1.36eae30af0cb3p-56, 0x1.4a385a63d07a7p-56,
                          -0x1.ff7128fd391f0p-55};
// s(r) ≈ (e^r − 1 − r)/r² on |r| ≤ ln2/32·(1 + 10⁻¹⁰), degree 4, fitted (iteratively
// reweighted least squares to near-minimax, 80-digit decimal arithmetic) to the weighted error
// r²·|s − (e^r − 1 − r)/r²|: at most 1.17e-17 with the coefficients rounded to double (0.05 ulp
// of 1; the degree-5 Taylor polynomial would have 4.5e-16).
constexpr double s[5] = {0x1.0000000000005p-1, 0x1.555555548f483p-3, 0x1.555555546003bp-5,
                         0x1.11123ad41852bp-7, 0x1.6c185cb507215p-10};
}  // namespace tang

// e^r for |r| ≤ ½ln2 (the AVX2 exp): the terms of degree 4…13 by Estrin's scheme (short dependency chains;
// they are < 3e-3 of the result, so their rounding does not matter), the last four by Horner.
template <typename Vec, typename Fma, typename Mul, typename Set>
inline Vec poly_impl(Vec r, Fma fma, Mul mul, Set set) {
  using namespace expc;
  const Vec r2 = mul(r, r), r4 = mul(r2, r2), r8 = mul(r4, r4);
  const Vec a0 = fma(set(c5), r, set(c4)), a1 = fma(set(c7), r, set(c6));
  const Vec a2 = fma(set(c9), r, set(c8)), a3 = fma(set(c11), r, set(c10));
  const Vec a4 = fma(set(c13), r, set(c12));
  const Vec b0 = fma(a1, r2, a0), b1 = fma(a3, r2, a2);
  Vec p = fma(a4, r8, fma(b1, r4, b0));
  p = fma(p, r, set(c3));
  p = fma(p, r, set(c2));
  p = fma(p, r, set(1.0));
  return fma(p, r, set(1.0));
}

#if defined(TANDEM_SIMD_AVX512)

constexpr int kWidth = 8;
constexpr const char* kIsa = "avx512";
using V = __m512d;
using Mask = __mmask8;
inline V set1(double x) { return _mm512_set1_pd(x); }
inline V zero() { return _mm512_setzero_pd(); }
inline V load(const double* p) { return _mm512_loadu_pd(p); }
inline V load(const double* p, Mask m) { return _mm512_maskz_loadu_pd(m, p); }
inline void store(double* p, V v) { _mm512_storeu_pd(p, v); }
inline void store(double* p, V v, Mask m) { _mm512_mask_storeu_pd(p, m, v); }
inline Mask first(int n) { return static_cast<Mask>((1u << n) - 1u); }  // lanes [0, n), n < 8
inline V fma(V a, V b, V c) { return _mm512_fmadd_pd(a, b, c); }
inline V add(V a, V b) { return _mm512_add_pd(a, b); }
inline V mul(V a, V b) { return _mm512_mul_pd(a, b); }
inline V min(V a, V b) { return _mm512_mask_min_pd(a, 0xFF, a, b); }
inline V zero_lanes(V a, Mask keep) { return _mm512_maskz_mov_pd(keep, a); }
inline double lane0(V a) { return _mm512_cvtsd_f64(a); }
inline double hsum(V a) {  // fixed order (GCC 12 warns inside _mm512_reduce_add_pd)
  a = _mm512_add_pd(a, _mm512_mask_shuffle_f64x2(a, 0xFF, a, a, 0x4E));  // + other 256-bit half
  a = _mm512_add_pd(a, _mm512_mask_shuffle_f64x2(a, 0xFF, a, a, 0xB1));  // + other 128-bit quarter
  a = _mm512_add_pd(a, _mm512_mask_permute_pd(a, 0xFF, a, 0x55));         // + neighbour
  return _mm512_cvtsd_f64(a);
}

// Tang's table-driven exp (P. T. P. Tang, "Table-driven implementation of the exponential
// function in IEEE floating-point arithmetic", ACM TOMS 15(2), 1989), with a 16-entry table
// that lives in four registers: x = (16m + j)·ln2/16 + r, j = 0…15, |r| ≤ ln2/32, and
//   e^x = 2^m · 2^(j/16) · e^r.
// k/16 = round(x·log₂e to a multiple of 1/16) by adding 1.5·2⁴⁸ (the low four mantissa bits
// of the sum are j = k mod 16, read directly as the permute index); r by the Cody–Waite split
// ln2 = ln2_hi + ln2_lo (ln2_hi has 21 trailing zero bits, so (k/16)·ln2_hi is exact for
// |k| < 2²¹). 2^(j/16) = T_j(1 + c_j) with T_j the double nearest to it and c_j the rounded
// relative remainder (|c_j| < 2⁻⁵³), both read by vpermi2pd; e^r − 1 = r + r²s(r) with s a
// near-minimax polynomial of degree 4 (error < 1.2e-17, tang::s below), then
//   e^x = 2^m · (T_j + T_j·(c_j + r + r²s(r)))   (one rounding by the FMA, one by vscalefpd,
// which scales by 2^⌊k/16⌋ = 2^m and also rounds into the subnormal range).
// exp_le_hi: for x ≤ hi already (or NaN); exp: any x.
inline V exp_le_hi(V x) {
  using namespace expc;
  x = _mm512_mask_max_pd(x, 0xFF, _mm512_set1_pd(lo), x);  // returns x (2nd operand) for NaN
  // Adding 1.5·2⁴⁸ (ulp 1/16) rounds x·log₂e to a multiple of 1/16: kq = k/16 exactly.
  const V magic = _mm512_set1_pd(0x1.8p48);
  const V z = _mm512_fmadd_pd(x, _mm512_set1_pd(log2e), magic);
  const V kq = _mm512_sub_pd(z, magic);
  V r = _mm512_fnmadd_pd(kq, _mm512_set1_pd(ln2_hi), x);  // exact product: kq has ≤ 15 bits
  r = _mm512_fnmadd_pd(kq, _mm512_set1_pd(ln2_lo), r);
  const __m512i j = _mm512_castpd_si512(z);  // low 4 bits = k mod 16 (two's complement)
  const V T = _mm512_permutex2var_pd(
      _mm512_setr_pd(tang::t[0], tang::t[1], tang::t[2], tang::t[3], tang::t[4], tang::t[5], tang::t[6], tang::t[7]), j,
      _mm512_setr_pd(tang::t[8], tang::t[9], tang::t[10], tang::t[11], tang::t[12], tang::t[13], tang::t[14],
                     tang::t[15]));
  const V c = _mm512_permutex2var_pd(
      _mm512_setr_pd(tang::c[0], tang::c[1], tang::c[2], tang::c[3], tang::c[4], tang::c[5], tang::c[6], tang::c[7]), j,
      _mm512_setr_pd(tang::c[8], tang::c[9], tang::c[10], tang::c[11], tang::c[12], tang::c[13], tang::c[14],
                     tang::c[15]));
  // e^r − 1 = r + r²s(r), s of degree 4 (Estrin).
  const V r2 = _mm512_mul_pd(r, r), r4 = _mm512_mul_pd(r2, r2);
  const V a0 = _mm512_fmadd_pd(_mm512_set1_pd(tang::s[1]), r, _mm512_set1_pd(tang::s[0]));
  const V a1 = _mm512_fmadd_pd(_mm512_set1_pd(tang::s[3]), r, _mm512_set1_pd(tang::s[2]));
  const V s = _mm512_fmadd_pd(_mm512_set1_pd(tang::s[4]), r4, _mm512_fmadd_pd(a1, r2, a0));
  const V p = _mm512_fmadd_pd(s, r2, _mm512_add_pd(r, c));
  const V y = _mm512_fmadd_pd(T, p, T);
  return _mm512_mask_scalef_pd(y, 0xFF, y, kq);  // · 2^⌊kq⌋ = 2^m
}

inline V exp(V x) { return exp_le_hi(_mm512_mask_min_pd(x, 0xFF, _mm512_set1_pd(expc::hi), x)); }

#elif defined(TANDEM_SIMD_AVX2)

constexpr int kWidth = 4;
constexpr const char* kIsa = "avx2";
using V = __m256d;
using Mask = __m256i;
inline V set1(double x) { return _mm256_set1_pd(x); }
inline V zero() { return _mm256_setzero_pd(); }
inline V load(const double* p) { return _mm256_loadu_pd(p); }
inline V load(const double* p, Mask m) { return _mm256_maskload_pd(p, m); }
inline void store(double* p, V v) { _mm256_storeu_pd(p, v); }
inline void store(double* p, V v, Mask m) { _mm256_maskstore_pd(p, m, v); }
inline Mask first(int n) {
  return _mm256_cmpgt_epi64(_mm256_set1_epi64x(n), _mm256_setr_epi64x(0, 1, 2, 3));
}
inline V fma(V a, V b, V c) { return _mm256_fmadd_pd(a, b, c); }
inline V add(V a, V b) { return _mm256_add_pd(a, b); }
inline V mul(V a, V b) { return _mm256_mul_pd(a, b); }
inline V min(V a, V b) { return _mm256_min_pd(a, b); }
inline V zero_lanes(V a, Mask keep) { return _mm256_and_pd(a, _mm256_castsi256_pd(keep)); }
inline double lane0(V a) { return _mm256_cvtsd_f64(a); }
inline double hsum(V a) {
  const __m128d s = _mm_add_pd(_mm256_castpd256_pd128(a), _mm256_extractf128_pd(a, 1));
  return _mm_cvtsd_f64(_mm_add_sd(s, _mm_unpackhi_pd(s, s)));
}

inline V poly(V r) {
  return poly_impl(r, [](V a, V b, V c) { return _mm256_fmadd_pd(a, b, c); },
                   [](V a, V b) { return _mm256_mul_pd(a, b); }, [](double c) { return _mm256_set1_pd(c); });
}

inline V exp(V x) {
  using namespace expc;
  x = _mm256_min_pd(_mm256_set1_pd(hi), _mm256_max_pd(_mm256_set1_pd(lo), x));  // NaN kept
  const V magic = _mm256_set1_pd(6755399441055744.0);  // 1.5·2⁵²: k lands in the low bits
  const V t = _mm256_fmadd_pd(x, _mm256_set1_pd(log2e), magic);
  const V k = _mm256_sub_pd(t, magic);
  V r = _mm256_fnmadd_pd(k, _mm256_set1_pd(ln2_hi), x);
  r = _mm256_fnmadd_pd(k, _mm256_set1_pd(ln2_lo), r);
  V p = poly(r);
  // 2^k = 2^k1 · 2^k2, k1 = ⌊k/2⌋, k2 = k − k1, both exponents in the normal range.
  const __m256i ki = _mm256_sub_epi64(_mm256_castpd_si256(t), _mm256_castpd_si256(magic));
  const __m256i kb = _mm256_srli_epi64(_mm256_add_epi64(ki, _mm256_set1_epi64x(2048)), 1);  // k1+1024
  const __m256i e1 = _mm256_slli_epi64(_mm256_sub_epi64(kb, _mm256_set1_epi64x(1)), 52);
  const __m256i e2 =
      _mm256_slli_epi64(_mm256_add_epi64(_mm256_sub_epi64(ki, kb), _mm256_set1_epi64x(2047)), 52);
  p = _mm256_mul_pd(p, _mm256_castsi256_pd(e1));
  return _mm256_mul_pd(p, _mm256_castsi256_pd(e2));
}

inline V exp_le_hi(V x) { return exp(x); }  // the clamp to hi is part of exp here

#else

constexpr int kWidth = 1;
constexpr const char* kIsa = "scalar";
using V = double;
using Mask = int;  // 0 or 1 lanes
inline V set1(double x) { return x; }
inline V zero() { return 0.0; }
inline V load(const double* p) { return *p; }
inline V load(const double* p, Mask m) { return m ? *p : 0.0; }
inline void store(double* p, V v) { *p = v; }
inline void store(double* p, V v, Mask m) {
  if (m) *p = v;
}
inline Mask first(int n) { return n > 0 ? 1 : 0; }
inline V fma(V a, V b, V c) { return std::fma(a, b, c); }
inline V add(V a, V b) { return a + b; }
inline V mul(V a, V b) { return a * b; }
inline V min(V a, V b) { return b < a ? b : a; }
inline V zero_lanes(V a, Mask keep) { return keep ? a : 0.0; }
inline double lane0(V a) { return a; }
inline double hsum(V a) { return a; }
inline V exp(V x) { return std::exp(x); }
inline V exp_le_hi(V x) { return std::exp(x); }

#endif

/// y[i] = exp(x[i]) for i < n (x and y may be the same array).
inline void exp_array(const double* x, double* y, long n) {
  long i = 0;
  for (; i + kWidth <= n; i += kWidth) store(y + i, exp(load(x + i)));
  if (i < n) {
    const Mask m = first(static_cast<int>(n - i));
    store(y + i, exp(load(x + i, m)), m);
  }
}

}  // namespace tandem::filter::simd
