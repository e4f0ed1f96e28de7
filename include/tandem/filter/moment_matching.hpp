#pragma once
/// @file
/// Exact moment matching of a multi-output GP at a Gaussian input (math-spec §5, (MM1)–(MM6)).
///
/// Given the GP g = (g_1..g_E) of a tandem::gp::GpModel and an input x ~ N(μ, Σ), computes
///   M = E[g(x)]            (dim E)                 (MM1)–(MM2)
///   V = Cov[g(x)]          (E×E, symmetric PSD)    (MM4')–(MM6), optionally + diag σ_n²
///   C = Cov[x, g(x)]       (D×E; C itself, not Σ⁻¹C) (MM3)
/// with x integrated out analytically (exact for the SE-ARD kernel).
///
/// Design (STYLE.md §2.1): the GpModel is the immutable Model; a MomentWorkspace built from it
/// is the Data and owns every buffer. `moments()` performs no heap allocation (proved by
/// test/filter/test_no_alloc.cpp) as long as D·N ≤ 16384, the size up to which Eigen keeps its
/// product blocking buffers on the stack (EIGEN_STACK_ALLOCATION_LIMIT).
///
/// Numerics (math-spec §11.2–§11.4):
///  - Σ is symmetrised into the workspace and never inverted; it may be singular (Σ = 0 gives
///    the deterministic prediction (G1)–(G2) exactly).
///  - Every inverse and log-determinant comes from a Cholesky factor of a symmetric matrix
///    I + T^½ Σ T^½ with T diagonal (the symmetric form of R_ab); det() is never called.
///  - All exponents of Q (amplitude, log-determinant and both non-positive quadratic forms of
///    (MM4')) are summed before one exp(), so nothing overflows and 0·∞ cannot occur.
///  - E_x[var_a(x)] = α_a² − tr(K̃_a⁻¹ Q^{aa}) is clamped at 0 and the clamping is counted.
///  - An output whose max_i q_{a,i}/α_a² < 1e-12 is flagged out of support (§11.4): there
///    M_a → m0_a, V_aa → α_a² (+σ_n²), C_{:,a} → 0, so a filter update through it is void.
///
/// Cost per call (§12): E·(D³/3 + N·D² + 5N·D) for M and C; per output pair a ≤ b,
/// 2N²D + N²·(exp + 4) + 2N·D² + O(D³) for V, plus 2N² for the trace when a = b. With shared
/// length-scales the N×N geometry is built once and each pair costs only 2N² (β_aᵀ Q β_b).

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "tandem/gp/gp_model.hpp"

namespace tandem::filter {

/// Outcome of one moment-matching call. Numerical trouble is reported here, never thrown.
enum class MomentCode {
  ok = 0,            ///< M, V and C were written
  non_finite_input,  ///< μ or Σ contains NaN/Inf; outputs untouched
  input_not_psd,     ///< I + T^½ Σ T^½ is not positive definite (Σ strongly indefinite);
                     ///< outputs untouched
};

/// Status of `moments()`: a code plus counted warnings (MuJoCo-style, STYLE.md §2).
struct MomentStatus {
  MomentCode code = MomentCode::ok;
  /// Number of outputs a whose E_x[var_a(x)] = α_a² − tr(K̃_a⁻¹Q^{aa}) came out negative and
  /// was clamped to 0 (§11.6). Only counted when V is computed.
  int clamped_variances = 0;
  /// Number of outputs a with max_i q_{a,i}/α_a² < 1e-12 (§11.4, far from the data).
  int out_of_support = 0;

  bool ok() const { return code == MomentCode::ok; }
  /// True when at least one output is out of support.
  bool any_out_of_support() const { return out_of_support > 0; }
};

/// Every buffer `moments()` needs, sized once from a model of dimensions (N, D, E).
/// A workspace may be reused with any model of the same (N, D, E); it holds no model data
/// between calls (no hidden cache). Memory: N² + O(N·(D+E) + D²) doubles.
class MomentWorkspace {
 public:
  /// Allocates for model.n() training points, model.d() inputs and model.e() outputs.
  explicit MomentWorkspace(const gp::GpModel& model);

  /// True when this workspace was sized for a model with the dimensions of `model`.
  bool fits(const gp::GpModel& model) const {
    return model.n() == n_ && model.d() == d_ && model.e() == e_;
  }

  /// When true (default) and model.shared_length_scales(), the length-scale-dependent
  /// geometry (q̂ and Q̂ of unit amplitude) is built once and shared by all outputs and
  /// pairs. Set false to force the general per-pair path (tests, benchmarks); the results
  /// agree to rounding.
  bool use_shared_geometry = true;

  // ---- buffers (public for inspection only; their content is scratch) ----
  Eigen::MatrixXd Sig;   ///< D×D symmetrised Σ
  Eigen::MatrixXd nu;    ///< N×D, row i = ν_iᵀ = (x_i − μ)ᵀ
  Eigen::MatrixXd W;     ///< D×N scaled / solved copies of νᵀ
  Eigen::MatrixXd A;     ///< D×D, I + Λ^{-½} Σ Λ^{-½}   (mean) or I + T^½ Σ T^½ (pair)
  Eigen::MatrixXd Ainv;  ///< D×D inverse of the pair matrix
  Eigen::MatrixXd G;     ///< D×D cross-term matrix of the (MM4') exponent
  Eigen::MatrixXd P;     ///< N×D, ν G
  Eigen::MatrixXd Q;     ///< N×N, Q^{ab} (or unit-amplitude Q̂)
  Eigen::MatrixXd q;     ///< N×E, q_a of (MM1)
  Eigen::MatrixXd Qbeta; ///< N×E, Q̂ β (shared path)
  Eigen::VectorXd s, t, y, wa, wb, h;  ///< D-vectors
  Eigen::VectorXd f, g;  ///< N-vectors: per-point parts of the (MM4') exponent
  Eigen::VectorXd Mc;    ///< E, M − m0
  Eigen::MatrixXd Vw;    ///< E×E result before it is copied out
  Eigen::MatrixXd Cw;    ///< D×E result before it is copied out
  Eigen::LLT<Eigen::MatrixXd> llt;  ///< D×D factor, pre-sized

 private:
  int n_, d_, e_;
};

/// Exact moments (MM1)–(MM6) of the GP `model` at x ~ N(μ, Σ).
///
/// @param model      GP with N training points, D inputs, E outputs.
/// @param ws         workspace built for a model of the same (N, D, E).
/// @param mu         μ, dim D.
/// @param Sigma      Σ, D×D, PSD (symmetrised internally; singular or zero allowed).
/// @param with_noise adds σ_{n,a}² to V_aa (the GP-ADF convention of (MM6), for filtering);
///                   false gives the moments of the latent function (PILCO).
/// @param M          out, dim E: (MM2) M_a = m0_a + β_aᵀ q_a.
/// @param V          out, E×E: (MM5) off-diagonal, (MM6) diagonal; exactly symmetric.
/// @param C          out, D×E: (MM3) C_{:,a} = Σ(Σ+Λ_a)⁻¹ Σ_i β_{a,i} q_{a,i} ν_i.
/// @return status; on a code other than ok the outputs are left untouched.
/// @throws tandem::Error only on wrong dimensions (a programming error at the boundary).
/// Allocates nothing on the heap (see file comment). Cost: see file comment.
MomentStatus moments(const gp::GpModel& model, MomentWorkspace& ws,
                     const Eigen::Ref<const Eigen::VectorXd>& mu,
                     const Eigen::Ref<const Eigen::MatrixXd>& Sigma, bool with_noise,
                     Eigen::Ref<Eigen::VectorXd> M, Eigen::Ref<Eigen::MatrixXd> V,
                     Eigen::Ref<Eigen::MatrixXd> C);

}  // namespace tandem::filter
