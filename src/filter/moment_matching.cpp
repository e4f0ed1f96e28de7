// Exact moment matching (math-spec §5, §11). Contract and derivation notes: the header;
// implementation notes and measurements: docs/filter-performance.md. The maths of one output
// pair: moment_pairs.hpp; their split between the caller and the worker: pair_scheduler.cpp.
#include "tandem/filter/moment_matching.hpp"

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <memory>
#include <cmath>
#include <limits>
#include <type_traits>

#include "moment_pairs.hpp"
#include "pair_scheduler.hpp"
#include "q_kernels.hpp"
#include "small_dense.hpp"
#include "tandem/core/assert.hpp"
#include "tandem/core/error.hpp"
#include "tandem/core/flush_denormals.hpp"
#include "tandem/filter/worker_thread.hpp"

namespace tandem::filter {

using Eigen::Index;

MomentWorkspace::MomentWorkspace(const gp::GpModel& m, WorkerThread* w)
    : worker(w),
      handover(std::make_unique<detail::PairHandover>(m.n(), m.d(), m.e() * (m.e() + 1) / 2, &pair1)),
      Sig(m.d(), m.d()), nu(m.n(), m.d()), A(m.d(), m.d()), Hm(m.d(), m.d()),
      Mx(m.d(), m.d()), q(m.n(), m.e()), R(m.n(), m.e()), g(m.n()), wq(m.n()), s(m.d()), t(m.d()),
      y(m.d()), Mc(m.e()), Vw(m.e(), m.e()), pair_val(m.e(), m.e()), pair_tr(m.e()),
      pair_ok(m.e(), m.e()), Cw(m.d(), m.e()), pair0(m.n(), m.d()), pair1(m.n(), m.d()),
      mine(m.e() * (m.e() + 1) / 2), n_(m.n()), d_(m.d()), e_(m.e()) {
  require(m.d() <= kernels::kMaxRuntimeD,
          "moment workspace: at most " + std::to_string(kernels::kMaxRuntimeD) + " inputs are supported");
}

MomentWorkspace::~MomentWorkspace() {
  settle();
}

namespace {

constexpr double kSupportFloor = 1e-12;  // §11.4

using detail::factor_scaled, detail::pair_geometry, detail::with_kd;

// (MM1) with unit amplitude into ws.g: q̂_i = |I+Λ^{-½}ΣΛ^{-½}|^{-½} exp(−½ ν_iᵀ(Σ+Λ_a)⁻¹ν_i),
// and ws.Hm = (Σ+Λ_a)⁻¹ = Λ^{-½}(I+Λ^{-½}ΣΛ^{-½})⁻¹Λ^{-½} for the C part.
bool mean_geometry(const gp::GpModel& model, MomentWorkspace& ws, int a) {
  const int D = model.d(), N = model.n();
  for (int d = 0; d < D; ++d) ws.s(d) = std::exp(-model.hyper().log_ell(a, d));
  if (!factor_scaled(ws.Sig, ws.s, ws.A)) return false;
  const double half_ld = dense::half_logdet(D, ws.A.data());
  dense::inverse(D, ws.A.data(), ws.Mx.data(), ws.Hm.data());
  for (int j = 0; j < D; ++j)
    for (int i = 0; i < D; ++i) ws.Hm(i, j) *= ws.s(i) * ws.s(j);
  with_kd(D, [&](auto kd) {
    kernels::quad_rows<decltype(kd)::value>(N, D, ws.nu.data(), ws.Hm.data(), -0.5, -half_ld, ws.g.data());
  });
  simd::exp_array(ws.g.data(), ws.g.data(), N);
  return true;
}

// (MM2)–(MM3) for output a with ws.q.col(a) set: C_a = Σ (Σ+Λ_a)⁻¹ Σ_i β_i q_i ν_i.
void mean_and_cov(const gp::GpModel& model, MomentWorkspace& ws, int a) {
  const int D = model.d(), N = model.n();
  const double* beta = model.beta().col(a).data();
  const double* qa = ws.q.col(a).data();
  double sum = 0.0;
  for (int i = 0; i < N; ++i) {
    ws.wq(i) = beta[i] * qa[i];
    sum += ws.wq(i);
  }
  ws.Mc(a) = sum;
  for (int d = 0; d < D; ++d) ws.t(d) = kernels::dot(N, 0, ws.nu.col(d).data(), ws.wq.data());
  dense::gemv(D, D, ws.Hm.data(), ws.t.data(), ws.y.data());
  dense::gemv(D, D, ws.Sig.data(), ws.y.data(), ws.Cw.col(a).data());
}

// Shared length-scales: one symmetric unit-amplitude Q̂; R(i, b) = Σ_{j>i} Q̂_ij β_b,j,
// pair_tr(a) = tr(K̃_a⁻¹Q̂) and pair_val(a, b) = β_aᵀQ̂β_b from the j ≥ i half.
bool shared_pairs(const gp::GpModel& model, MomentWorkspace& ws) {
  const int D = model.d(), N = model.n(), E = model.e();
  auto& sc = ws.pair0;
  const auto& beta = model.beta();
  bool ok = true;
  with_kd(D, [&](auto kd) {
    constexpr int KD = decltype(kd)::value;
    const double lp = pair_geometry<KD>(model, ws.Sig, ws.nu, sc, 0, 0, 0.0);
    if (std::isnan(lp)) {
      ok = false;
      return;
    }
    ws.pair_tr.setZero();
    ws.g.setZero();  // diagonal Q̂_ii
    for (int i = 0; i < N; ++i) {
      kernels::sym_row<KD>(N, D, ws.nu.data(), sc.P.data(), sc.f.data(), lp, i, sc.qrow.data());
      const double qii = sc.qrow(i);
      ws.g(i) = qii;
      for (int b = 0; b < E; ++b) ws.R(i, b) = kernels::dot(N, i + 1, sc.qrow.data(), beta.col(b).data());
      for (int a = 0; a < E; ++a) {
        const double* iKi = model.inv_gram(a).data() + static_cast<Index>(i) * N;
        ws.pair_tr(a) += iKi[i] * qii + 2.0 * kernels::dot(N, i + 1, sc.qrow.data(), iKi);
      }
    }
    for (int a = 0; a < E; ++a)
      for (int b = a; b < E; ++b) {
        double v = 0.0;
        for (int i = 0; i < N; ++i)
          v += ws.g(i) * beta(i, a) * beta(i, b) + beta(i, a) * ws.R(i, b) + beta(i, b) * ws.R(i, a);
        ws.pair_val(a, b) = v;
      }
  });
  return ok;
}

}  // namespace

MomentStatus moments(const gp::GpModel& model, MomentWorkspace& ws,
                     const Eigen::Ref<const Eigen::VectorXd>& mu,
                     const Eigen::Ref<const Eigen::MatrixXd>& Sigma, bool with_noise,
                     Eigen::Ref<Eigen::VectorXd> M, Eigen::Ref<Eigen::MatrixXd> V,
                     Eigen::Ref<Eigen::MatrixXd> C) {
  // Boundary checks without building strings on the success path (no allocation).
  if (!ws.fits(model)) throw Error("moments: workspace was built for a model of other dimensions");
  const int D = model.d(), E = model.e(), N = model.n();
  if (mu.size() != D || Sigma.rows() != D || Sigma.cols() != D)
    throw Error("moments: mu must have D entries and Sigma must be D×D");
  if (M.size() != E || V.rows() != E || V.cols() != E || C.rows() != D || C.cols() != E)
    throw Error("moments: outputs must be M (E), V (E×E) and C (D×E)");
  // Subnormal exponentials (a belief far from the data) would cost ~100× each: flushed, so the
  // cost does not depend on the belief; the caller's floating-point state is restored.
  const FlushDenormals ftz;

  MomentStatus st;
  if (!mu.allFinite() || !Sigma.allFinite()) {
    st.code = MomentCode::non_finite_input;
    return st;
  }
  for (int j = 0; j < D; ++j)
    for (int i = 0; i < D; ++i) ws.Sig(i, j) = i == j ? Sigma(i, i) : 0.5 * (Sigma(i, j) + Sigma(j, i));
  const auto& X = model.inputs();
  for (int d = 0; d < D; ++d)
    for (int i = 0; i < N; ++i) ws.nu(i, d) = X(i, d) - mu(d);

  const bool shared = ws.use_shared_geometry && model.shared_length_scales();

  // The general covariance pairs start on the worker first; they need only Σ and ν (copied
  // into an input buffer the worker is not using, see PairHandover).
  const bool threaded = !shared && ws.worker != nullptr && E > 1;
  const int npairs = E * (E + 1) / 2;
  TANDEM_ASSERT(ws.handover != nullptr && ws.mine.size() == npairs && ws.pair_ok.rows() == E &&
                    ws.pair0.P.rows() == N && ws.pair1.P.rows() == N,
                "moments: the workspace's pair buffers were not sized for (N, E) (fits() passed)");
  const detail::PairJob job = threaded ? detail::start_pairs(model, ws) : detail::PairJob{};

  // ---- (MM1)–(MM3) ----
  bool mean_ok = true;
  for (int a = 0; a < E && mean_ok; ++a) {
    if ((a == 0 || !shared) && !mean_geometry(model, ws, a)) {
      mean_ok = false;
      break;
    }
    double gmax = 0.0;
    for (int i = 0; i < N; ++i) gmax = std::max(gmax, ws.g(i));
    if (gmax < kSupportFloor) ++st.out_of_support;
    const double sa = model.signal_var(a);
    for (int i = 0; i < N; ++i) ws.q(i, a) = sa * ws.g(i);
    mean_and_cov(model, ws, a);
  }

  // ---- (MM4')–(MM6) ----
  bool pairs_ok = true;
  if (shared) {
    pairs_ok = mean_ok && shared_pairs(model, ws);
    if (pairs_ok)
      for (int a = 0; a < E; ++a) {
        const double sa = model.signal_var(a);
        ws.pair_tr(a) *= sa * sa;
        for (int b = a; b < E; ++b) ws.pair_val(a, b) *= sa * model.signal_var(b);
      }
  } else {
    detail::complete_pairs(model, ws, threaded, job);
    for (int a = 0; a < E; ++a)
      for (int b = a; b < E; ++b) pairs_ok = pairs_ok && ws.pair_ok(a, b) == 1;
  }
  if (!mean_ok || !pairs_ok) {
    st.code = MomentCode::input_not_psd;
    return st;
  }
  dense::centre_pairs(E, ws.pair_val.data(), ws.Mc.data(), ws.Vw.data());
  for (int a = 0; a < E; ++a) {
    double ev = model.signal_var(a) - ws.pair_tr(a);  // E_x[var_a(x)]
    if (ev < 0.0) {
      ev = 0.0;
      ++st.clamped_variances;
    }
    ws.Vw(a, a) += ev + (with_noise ? model.noise_var(a) : 0.0);
  }

  M = model.mean() + ws.Mc;
  V = ws.Vw;
  C = ws.Cw;
  return st;
}

}  // namespace tandem::filter
