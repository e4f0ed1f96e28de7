#pragma once
// Private to libtandem: the few dense D×D operations of the filter on raw column-major
// storage (leading dimension = size), written out so that a fixed-size and a dynamic-size
// workspace execute exactly the same arithmetic (bit-identical results), and nothing allocates.
// They are kept out of line (TANDEM_DENSE): inlined into code with compile-time sizes, the
// compiler could vectorise and contract (FMA) them differently than with runtime sizes.
#include <cmath>

#if defined(__GNUC__)
#define TANDEM_DENSE inline __attribute__((noinline))
#else
#define TANDEM_DENSE inline
#endif

namespace tandem::filter::dense {

/// In place lower Cholesky factor of the symmetric n×n matrix A (lower triangle read; the
/// strict upper triangle is zeroed). Returns false when A is not positive definite.
TANDEM_DENSE bool chol(int n, double* A) {
  for (int j = 0; j < n; ++j) {
    double d = A[j * n + j];
    for (int k = 0; k < j; ++k) d -= A[k * n + j] * A[k * n + j];
    if (!(d > 0.0) || !std::isfinite(d)) return false;
    const double ljj = std::sqrt(d);
    A[j * n + j] = ljj;
    for (int i = j + 1; i < n; ++i) {
      double s = A[j * n + i];
      for (int k = 0; k < j; ++k) s -= A[k * n + i] * A[k * n + j];
      A[j * n + i] = s / ljj;
    }
    for (int i = 0; i < j; ++i) A[j * n + i] = 0.0;
  }
  return true;
}

/// Σ log L_jj = ½ log|A| of the factor from chol().
TANDEM_DENSE double half_logdet(int n, const double* L) {
  double s = 0.0;
  for (int j = 0; j < n; ++j) s += std::log(L[j * n + j]);
  return s;
}

/// X := L⁻¹ X for X n×m (column-major, leading dimension ldx).
TANDEM_DENSE void solve_lower(int n, const double* L, int m, double* X, int ldx) {
  for (int c = 0; c < m; ++c) {
    double* x = X + c * ldx;
    for (int i = 0; i < n; ++i) {
      double s = x[i];
      for (int k = 0; k < i; ++k) s -= L[k * n + i] * x[k];
      x[i] = s / L[i * n + i];
    }
  }
}

/// A⁻¹ (n×n, symmetric, both triangles written) from the factor L of A; M is n×n scratch.
/// M = L⁻¹ is lower triangular: column c is solved from row c on only (the rows above are 0
/// and contribute exact zeros), with the reciprocals of diag L formed once.
TANDEM_DENSE void inverse(int n, const double* L, double* M, double* Ainv) {
  double rd[64];  // n ≤ kernels::kMaxRuntimeD = 64 (checked by the workspaces)
  for (int i = 0; i < n; ++i) rd[i] = 1.0 / L[i * n + i];
  for (int c = 0; c < n; ++c) {
    double* x = M + c * n;
    for (int i = 0; i < c; ++i) x[i] = 0.0;
    x[c] = rd[c];
    for (int i = c + 1; i < n; ++i) {
      double s = 0.0;
      for (int k = c; k < i; ++k) s -= L[k * n + i] * x[k];
      x[i] = s * rd[i];
    }
  }
  for (int c = 0; c < n; ++c)
    for (int r = c; r < n; ++r) {  // (L⁻ᵀL⁻¹)_rc = Σ_{k ≥ r} M_kr M_kc
      double s = 0.0;
      for (int k = r; k < n; ++k) s += M[r * n + k] * M[c * n + k];
      Ainv[c * n + r] = s;
      Ainv[r * n + c] = s;
    }
}

/// out = I + diag(s) A diag(s) (n×n).
TANDEM_DENSE void scaled_plus_identity(int n, const double* A, const double* s, double* out) {
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) out[j * n + i] = s[i] * A[j * n + i] * s[j] + (i == j ? 1.0 : 0.0);
}

/// y = A x, A n×m (leading dimension n).
TANDEM_DENSE void gemv(int n, int m, const double* A, const double* x, double* y) {
  for (int i = 0; i < n; ++i) {
    double v = 0.0;
    for (int k = 0; k < m; ++k) v += A[k * n + i] * x[k];
    y[i] = v;
  }
}

/// y = b + Aᵀx, A n×m (leading dimension n), x dim n, y and b dim m.
TANDEM_DENSE void add_atx(int n, int m, const double* A, const double* x, const double* b, double* y) {
  for (int j = 0; j < m; ++j) {
    double v = b[j];
    for (int k = 0; k < n; ++k) v += A[j * n + k] * x[k];
    y[j] = v;
  }
}

/// Y = C − AᵀA, A n×m (leading dimension n), C and Y m×m.
TANDEM_DENSE void sub_ata(int n, int m, const double* A, const double* C, double* Y) {
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) {
      double v = C[j * m + i];
      for (int k = 0; k < n; ++k) v -= A[i * n + k] * A[j * n + k];
      Y[j * m + i] = v;
    }
}

/// Σ_i x_i².
TANDEM_DENSE double sumsq(int n, const double* x) {
  double v = 0.0;
  for (int i = 0; i < n; ++i) v += x[i] * x[i];
  return v;
}

/// The three D×D forms of a pair: G = H − w_a B⁻¹ w_b, H_a = H + w_a B⁻¹ w_a,
/// H_b = H + w_b B⁻¹ w_b with H = diag(h), w diagonal.
TANDEM_DENSE void pair_forms(int n, const double* h, const double* wa, const double* wb, const double* Binv,
                             double* G, double* Ha, double* Hb) {
  for (int c = 0; c < n; ++c)
    for (int r = 0; r < n; ++r) {
      const double dh = r == c ? h[r] : 0.0, bi = Binv[c * n + r];
      G[c * n + r] = dh - wa[r] * bi * wb[c];
      Ha[c * n + r] = dh + wa[r] * bi * wa[c];
      Hb[c * n + r] = dh + wb[r] * bi * wb[c];
    }
}

/// V(a, b) = V(b, a) = P(a, b) − m_a m_b for a ≤ b (n×n), from the upper triangle of P.
TANDEM_DENSE void centre_pairs(int n, const double* P, const double* m, double* V) {
  for (int a = 0; a < n; ++a)
    for (int b = a; b < n; ++b) {
      V[b * n + a] = P[b * n + a] - m[a] * m[b];
      V[a * n + b] = V[b * n + a];
    }
}

}  // namespace tandem::filter::dense
