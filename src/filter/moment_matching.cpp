// Exact moment matching (math-spec §5, §11). Contract and derivation notes: the header;
// implementation notes and measurements: docs/filter-performance.md.
#include "tandem/filter/moment_matching.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <cmath>
#include <limits>
#include <type_traits>

#include "q_kernels.hpp"
#include "small_dense.hpp"
#include "tandem/core/assert.hpp"
#include "tandem/core/error.hpp"
#include "tandem/filter/worker_thread.hpp"

namespace tandem::filter {

using Eigen::Index;

namespace detail {

// The two-thread state of a workspace. A call with a worker copies Σ and ν into one of two
// input buffers and posts that buffer to the worker; the worker writes its results into
// val/tr/ok and marks pair k done with the call's generation. A worker descheduled inside a
// pair may finish it after the call returned (the caller completed that pair itself), so the
// buffer it reads must not be rewritten: the next call takes the other buffer while the last
// job this workspace saw started has not finished (the worker runs one job at a time, so at
// most one buffer is ever in use by it).
struct PairHandover {
  struct Inputs {
    Eigen::MatrixXd Sig;
    Eigen::MatrixXd nu;
    std::atomic<int> next{0};  // the pair counter both threads claim from
    const gp::GpModel* model = nullptr;
    std::uint64_t gen = 0;
    PairHandover* h = nullptr;
    void (*hook)(void*) = nullptr;  // MomentProbe::worker_hook
    void* hook_ctx = nullptr;
  };
  PairHandover(int n, int d, int units, PairScratch* worker_scratch)
      : val(units), tr(units), ok(units), done(new std::atomic<std::uint64_t>[static_cast<std::size_t>(units)]),
        taken(new std::atomic<std::uint64_t>[static_cast<std::size_t>(units)]), sc(worker_scratch) {
    for (Inputs& b : in) {
      b.Sig.resize(d, d);
      b.nu.resize(n, d);
      b.h = this;
    }
    for (int k = 0; k < units; ++k) {
      done[static_cast<std::size_t>(k)].store(0, std::memory_order_relaxed);
      taken[static_cast<std::size_t>(k)].store(0, std::memory_order_relaxed);
    }
  }
  Inputs in[2];
  Eigen::VectorXd val, tr;                         // the worker's result per pair index
  Eigen::Matrix<signed char, Eigen::Dynamic, 1> ok;
  std::unique_ptr<std::atomic<std::uint64_t>[]> done;  // generation whose pair k the worker finished
  std::unique_ptr<std::atomic<std::uint64_t>[]> taken;  // generation whose pair k the caller completed
  PairScratch* sc;                                 // the worker's scratch (ws.pair1)
  std::uint64_t gen = 0;                           // calls with a worker so far
  WorkerThread* started_worker = nullptr;          // the last job the worker started: ticket, buffer
  std::uint64_t started_ticket = 0;
  int started_buf = 0;
};

}  // namespace detail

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

void MomentWorkspace::settle() {
  auto& h = *handover;
  if (h.started_worker != nullptr) h.started_worker->wait_finished(h.started_ticket);
}

namespace {

constexpr double kSupportFloor = 1e-12;  // §11.4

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

// The worker's part: claim pairs from the buffer's counter until none is left, each into the
// worker's own slot, marked done with the call's generation; a pair the caller has meanwhile
// completed itself is dropped. It reads only the buffer, the model and its scratch (see
// PairHandover).
void worker_pairs(void* p) {
  auto& in = *static_cast<detail::PairHandover::Inputs*>(p);
  auto& h = *in.h;
  const gp::GpModel& model = *in.model;
  const int E = model.e(), npairs = E * (E + 1) / 2;
  for (int k = in.next.fetch_add(1, std::memory_order_relaxed); k < npairs;
       k = in.next.fetch_add(1, std::memory_order_relaxed)) {
    if (in.hook != nullptr) in.hook(in.hook_ctx);
    int a = 0, b = 0;
    pair_of_index(k, E, &a, &b);
    // Dropped as soon as the caller has completed this pair itself (it no longer needs it).
    const std::atomic<std::uint64_t>& tk = h.taken[static_cast<std::size_t>(k)];
    if (compute_pair(model, in.Sig, in.nu, *h.sc, a, b, &h.val(k), &h.tr(k), &h.ok(k),
                         [&] { return tk.load(std::memory_order_relaxed) == in.gen; }))
      h.done[static_cast<std::size_t>(k)].store(in.gen, std::memory_order_release);
  }
}

// Pair (a, b)'s result into the workspace's result slots (pair_ok; pair_val and, for a = b,
// pair_tr when B_ab was PD), whichever thread computed it.
void store_pair(MomentWorkspace& ws, int a, int b, double val, double tr, signed char ok) {
  ws.pair_ok(a, b) = ok;
  if (ok) {
    ws.pair_val(a, b) = val;
    if (a == b) ws.pair_tr(a) = tr;
  }
}

// The caller's pair k into the workspace's result slots.
template <class Stop = kernels::NoStop>
bool caller_pair(const gp::GpModel& model, MomentWorkspace& ws, int k, Stop stop = {}) {
  int a = 0, b = 0;
  pair_of_index(k, model.e(), &a, &b);
  double val = 0.0, tr = 0.0;
  signed char ok = 0;
  if (!compute_pair(model, ws.Sig, ws.nu, ws.pair0, a, b, &val, &tr, &ok, stop)) return false;
  store_pair(ws, a, b, val, tr, ok);
  return true;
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
  auto& H = *ws.handover;
  detail::PairHandover::Inputs* in = nullptr;
  std::uint64_t ticket = 0;
  int buf = 0;
  if (threaded) {
    if (H.started_worker != nullptr && !H.started_worker->finished(H.started_ticket)) buf = 1 - H.started_buf;
    in = &H.in[buf];
    in->Sig = ws.Sig;
    in->nu = ws.nu;
    in->model = &model;
    in->gen = ++H.gen;
    in->hook = ws.probe != nullptr ? ws.probe->worker_hook : nullptr;
    in->hook_ctx = ws.probe != nullptr ? ws.probe->worker_hook_ctx : nullptr;
    in->next.store(0, std::memory_order_relaxed);  // published by post()
    ws.mine.setZero();
    ticket = ws.worker->post(&worker_pairs, in);
  }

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
    int own = 0, from_worker = 0, redundant = 0;
    bool revoked = false;
    if (!threaded) {
      for (int k = 0; k < npairs; ++k) caller_pair(model, ws, k);
      own = npairs;
    } else {
      for (int k = in->next.fetch_add(1, std::memory_order_relaxed); k < npairs;
           k = in->next.fetch_add(1, std::memory_order_relaxed)) {
        caller_pair(model, ws, k);
        ws.mine(k) = 1;
        ++own;
      }
      const auto t0 = ws.probe != nullptr ? std::chrono::steady_clock::now() : std::chrono::steady_clock::time_point{};
      if (ws.worker->revoke(ticket)) {
        revoked = true;  // the worker never started: every pair was claimed by the caller
      } else {
        H.started_worker = ws.worker;
        H.started_ticket = ticket;
        H.started_buf = buf;
        // Pairs the worker claimed: its result if it is in, else the caller's own, computed
        // until the worker's result arrives (never waiting for a descheduled worker).
        const std::uint64_t gen = in->gen;
        for (int k = 0; k < npairs; ++k) {
          if (ws.mine(k)) continue;
          const std::atomic<std::uint64_t>& dk = H.done[static_cast<std::size_t>(k)];
          if (dk.load(std::memory_order_acquire) != gen &&
              caller_pair(model, ws, k, [&] { return dk.load(std::memory_order_acquire) == gen; })) {
            H.taken[static_cast<std::size_t>(k)].store(gen, std::memory_order_relaxed);  // the worker may drop it
            ++own;
            ++redundant;
            continue;
          }
          int a = 0, b = 0;
          pair_of_index(k, E, &a, &b);
          store_pair(ws, a, b, H.val(k), H.tr(k), H.ok(k));
          ++from_worker;
        }
      }
      if (ws.probe != nullptr)
        ws.probe->finish_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    }
    if (ws.probe != nullptr) {
      ws.probe->caller_units = own;
      ws.probe->worker_units = from_worker;
      ws.probe->redundant_units = redundant;
      ws.probe->revoked = revoked;
      if (!threaded) ws.probe->finish_us = 0.0;
    }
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
