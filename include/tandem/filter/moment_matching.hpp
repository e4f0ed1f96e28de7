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
/// test/filter/test_no_alloc.cpp), also when a worker thread takes part.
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
/// Implementation (docs/filter-performance.md): the exponent of (MM4') is written
/// f_i + g_j + ν_iᵀ G ν_j (rank D); each entry of Q^{ab} is formed, exponentiated by a
/// vectorised exp exact to double precision (AVX-512 / AVX2, portable fallback) and reduced into
/// β_aᵀQβ_b and tr(K̃_a⁻¹Q) in the same pass, row by row, without storing Q. For a = b only
/// j ≥ i is computed (Q^{aa} is symmetric).
///
/// Cost per call (§12): E·(D³/3 + 2N·D²) for M and C; per output pair a < b,
/// N²·(D + exp + 2) + 3N·D² + O(D³) for V, half the N² part when a = b (plus N² for the
/// trace). With shared length-scales one symmetric Q̂ serves all pairs: N²/2·(D + exp + 2E).

#include <Eigen/Core>
#include <memory>

#include "tandem/gp/gp_model.hpp"

namespace tandem::filter {

/// Outcome of one moment-matching call. Numerical trouble is reported here, never thrown.
enum class MomentCode {
  ok = 0,            ///< M, V and C were written
  non_finite_input,  ///< μ or Σ contains NaN/Inf; outputs untouched
  input_not_psd,     ///< I + T^½ Σ T^½ is not positive definite (Σ strongly indefinite);
                     ///< outputs untouched
  non_finite_output, ///< filter::predict only: the predicted moments overflowed (a finite but
                     ///< far-off belief, e.g. after an absurd observation); outputs not meaningful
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

class WorkerThread;

/// Optional record of how one `moments()` call split its output pairs between the calling
/// thread and the worker (benchmarks and tests: MomentWorkspace::probe, null by default; when
/// null nothing is measured or called).
struct MomentProbe {
  int caller_units = 0;     ///< output pairs whose result came from the calling thread
  int worker_units = 0;     ///< output pairs whose result came from the worker
  int redundant_units = 0;  ///< of caller_units: pairs the worker held, completed by the caller
  bool revoked = false;     ///< the worker had not started the call's job: revoked, never run
  double finish_us = 0.0;   ///< time from the caller finding no pair left to claim to all pairs in
  /// Tests: called on the worker before each pair it has claimed (e.g. to block it there).
  void (*worker_hook)(void*) = nullptr;
  void* worker_hook_ctx = nullptr;
};

namespace detail {
struct PairHandover;  // the two-thread hand-over of a workspace (src/filter/pair_scheduler.hpp)
}  // namespace detail

/// Per-pair scratch of the covariance part; one per thread that works on pairs.
struct PairScratch {
  explicit PairScratch(int n, int d)
      : P(n, d), f(n), g(n), qrow(n), B(d, d), Binv(d, d), G(d, d), Ha(d, d), Hb(d, d), t(d),
        wa(d), wb(d), h(d) {}
  Eigen::MatrixXd P;     ///< N×D, ν G
  Eigen::VectorXd f, g;  ///< N: per-point parts of the (MM4') exponent (half log-prefactor in)
  Eigen::VectorXd qrow;  ///< N: one row of Q̂ (shared path)
  Eigen::MatrixXd B, Binv, G, Ha, Hb;  ///< D×D: chol(I + T^½ΣT^½), its inverse, cross and per-point forms
  Eigen::VectorXd t, wa, wb, h;        ///< D
};

/// Every buffer `moments()` needs, sized once from a model of dimensions (N, D, E).
/// A workspace may be reused with any model of the same (N, D, E); it holds no model data
/// between calls (no hidden cache). Memory: O(N·(D+E) + E² + D²) doubles (the N×N matrices
/// Q^{ab} are never stored: each is reduced as it is computed).
///
/// Sizes are taken from the model at run time; the kernels are nevertheless compiled for the
/// input dimension D when D ≤ 10 (src/filter/moment_pairs.hpp, `with_kd`), so the small D of
/// the filters cost what a compile-time size would.
class MomentWorkspace {
 public:
  /// Allocates for model.n() training points, model.d() inputs and model.e() outputs.
  /// @param worker  optional second thread (not owned; must outlive the workspace) that
  ///                computes output pairs of (MM4')–(MM6) alongside the caller. Each pair is
  ///                computed by the same code from the same inputs whichever thread takes it, so
  ///                the results do not depend on whether a worker is given.
  /// @throws tandem::Error if model.d() exceeds the kernels' limit (64 inputs).
  explicit MomentWorkspace(const gp::GpModel& model, WorkerThread* worker = nullptr);
  /// Calls settle().
  ~MomentWorkspace();
  /// Returns once no worker is still finishing a pair of an earlier call of this workspace
  /// (see moments(): a worker descheduled in the middle of a pair may finish it after the call
  /// returned, reading the model). Call it before destroying or changing a model that was used
  /// with this workspace while the workspace lives on; the destructor calls it.
  void settle();
  MomentWorkspace(const MomentWorkspace&) = delete;
  MomentWorkspace& operator=(const MomentWorkspace&) = delete;

  /// True when this workspace was sized for a model with the dimensions of `model`.
  bool fits(const gp::GpModel& model) const {
    return model.n() == n_ && model.d() == d_ && model.e() == e_;
  }

  /// When true (default) and model.shared_length_scales(), the length-scale-dependent
  /// geometry (q̂ and Q̂ of unit amplitude) is built once and shared by all outputs and
  /// pairs. Set false to force the general per-pair path (tests, benchmarks); the results
  /// agree to rounding.
  bool use_shared_geometry = true;
  /// Second thread for the output pairs, or null (see the constructor).
  WorkerThread* worker = nullptr;
  /// When set, each call writes how its pairs were split (see MomentProbe); null by default.
  MomentProbe* probe = nullptr;
  /// Internal: what a call hands to the worker (double-buffered inputs, the worker's results).
  std::unique_ptr<detail::PairHandover> handover;

  // ---- buffers (public for inspection only; their content is scratch) ----
  Eigen::MatrixXd Sig;            ///< D×D symmetrised Σ
  Eigen::MatrixXd nu;             ///< N×D, row i = ν_iᵀ = (x_i − μ)ᵀ
  Eigen::MatrixXd A, Hm, Mx;      ///< D×D: factor of I + Λ^{-½}ΣΛ^{-½}, (Σ + Λ_a)⁻¹ and scratch
  Eigen::MatrixXd q;              ///< N×E, q_a of (MM1)
  Eigen::MatrixXd R;              ///< N×E row sums of Q̂ β (shared path)
  Eigen::VectorXd g, wq;          ///< N-vectors of the mean part
  Eigen::VectorXd s, t, y;        ///< D-vectors
  Eigen::VectorXd Mc;             ///< E, M − m0
  Eigen::MatrixXd Vw;             ///< E×E result before it is copied out
  Eigen::MatrixXd pair_val;       ///< E×E, β_aᵀ Q^{ab} β_b per computed pair (a ≤ b)
  Eigen::VectorXd pair_tr;        ///< E, tr(K̃_a⁻¹ Q^{aa})
  Eigen::Matrix<signed char, Eigen::Dynamic, Eigen::Dynamic> pair_ok;  ///< per pair: 1 when B_ab was PD
  Eigen::MatrixXd Cw;             ///< D×E result before it is copied out
  PairScratch pair0, pair1;       ///< scratch of the calling thread and of the worker
  Eigen::Matrix<signed char, Eigen::Dynamic, 1> mine;  ///< per pair: 1 when the caller computed it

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
///
/// With a worker (ws.worker set, general path, E > 1) the output pairs are posted to the worker
/// before the mean part and then claimed by both threads from one counter. The caller never
/// waits for the worker: when no pair is left to claim it revokes the job if the worker has not
/// started it (the worker then never runs it), and computes any pair the worker still holds
/// itself (same code, same inputs, its own slot: the same bits), dropping its copy as soon as the
/// worker's result is in. A worker descheduled inside a pair can therefore still be running
/// after the call has returned: it reads only its own copy of Σ and ν (two copies in the
/// workspace, the next call takes the other one), its own scratch and the model. So the model of
/// a threaded call must outlive the workspace, or `ws.settle()` must be called before it goes.
MomentStatus moments(const gp::GpModel& model, MomentWorkspace& ws,
                     const Eigen::Ref<const Eigen::VectorXd>& mu,
                     const Eigen::Ref<const Eigen::MatrixXd>& Sigma, bool with_noise,
                     Eigen::Ref<Eigen::VectorXd> M, Eigen::Ref<Eigen::MatrixXd> V,
                     Eigen::Ref<Eigen::MatrixXd> C);

}  // namespace tandem::filter
