// Exact moment matching (math-spec §5, §11). Contract and derivation notes: the header.
#include "tandem/filter/moment_matching.hpp"

#include <algorithm>
#include <cmath>

#include "tandem/core/error.hpp"

namespace tandem::filter {

using Eigen::Index;

MomentWorkspace::MomentWorkspace(const gp::GpModel& m)
    : Sig(m.d(), m.d()), nu(m.n(), m.d()), W(m.d(), m.n()), A(m.d(), m.d()), Ainv(m.d(), m.d()),
      G(m.d(), m.d()), P(m.n(), m.d()), Q(m.n(), m.n()), q(m.n(), m.e()), Qbeta(m.n(), m.e()),
      s(m.d()), t(m.d()), y(m.d()), wa(m.d()), wb(m.d()), h(m.d()), f(m.n()), g(m.n()),
      Mc(m.e()), Vw(m.e(), m.e()), Cw(m.d(), m.e()), llt(m.d()), n_(m.n()), d_(m.d()), e_(m.e()) {}

namespace {

constexpr double kSupportFloor = 1e-12;  // §11.4

// A = I + diag(s) Σ diag(s); factor it into ws.llt. Returns false when not PD.
bool factor_scaled(MomentWorkspace& ws, const Eigen::VectorXd& s) {
  const Index D = ws.Sig.rows();
  for (Index j = 0; j < D; ++j)
    for (Index i = 0; i < D; ++i) ws.A(i, j) = s(i) * ws.Sig(i, j) * s(j) + (i == j ? 1.0 : 0.0);
  ws.llt.compute(ws.A);
  return ws.llt.info() == Eigen::Success;
}

double log_det_llt(const MomentWorkspace& ws) {
  return 2.0 * ws.llt.matrixLLT().diagonal().array().log().sum();
}

// (MM1) with unit amplitude into ws.g: q̂_i = |I+Λ^{-½}ΣΛ^{-½}|^{-½} exp(−½‖L⁻¹Λ^{-½}ν_i‖²).
// Leaves ws.s = ℓ_a^{-1} and ws.llt = chol(I + Λ^{-½}ΣΛ^{-½}) for the C solve.
bool mean_geometry(const gp::GpModel& model, MomentWorkspace& ws, int a) {
  ws.s = (-model.hyper().log_ell.row(a).transpose().array()).exp();
  if (!factor_scaled(ws, ws.s)) return false;
  const double half_ld = 0.5 * log_det_llt(ws);
  ws.W.noalias() = ws.s.asDiagonal() * ws.nu.transpose();
  ws.llt.matrixL().solveInPlace(ws.W);
  for (Index i = 0; i < ws.W.cols(); ++i) ws.g(i) = std::exp(-half_ld - 0.5 * ws.W.col(i).squaredNorm());
  return true;
}

// (MM3) for output a with ws.q.col(a) set: C_a = Σ Λ^{-½}(I+Λ^{-½}ΣΛ^{-½})⁻¹Λ^{-½} Σ_i β_i q_i ν_i.
void mean_and_cov(const gp::GpModel& model, MomentWorkspace& ws, int a) {
  ws.f = model.beta().col(a).cwiseProduct(ws.q.col(a));
  ws.Mc(a) = ws.f.sum();
  ws.t.noalias() = ws.nu.transpose() * ws.f;
  ws.y = ws.s.cwiseProduct(ws.t);
  ws.llt.solveInPlace(ws.y);
  ws.y.array() *= ws.s.array();
  ws.Cw.col(a).noalias() = ws.Sig * ws.y;
}

// (MM4') into ws.Q for the pair (a, b), with the extra log-amplitude `log_amp` added to every
// exponent. T = Λ_a⁻¹+Λ_b⁻¹, B = I + T^½ΣT^½ = LLᵀ, w_a = Λ_a⁻¹T^{-½}, w_b = Λ_b⁻¹T^{-½},
// h = (Λ_a+Λ_b)⁻¹ (diagonal). Exponent_ij = f_i + g_j + ν_iᵀ G ν_j ≤ 0 with
//   f_i = −½(ν_iᵀhν_i + ‖L⁻¹w_aν_i‖²), g_j = −½(ν_jᵀhν_j + ‖L⁻¹w_bν_j‖²), G = h − w_a B⁻¹ w_b,
// i.e. −½ r_ijᵀ(Λ_a+Λ_b)⁻¹r_ij − ½ d_ijᵀ(C_ab+Σ)⁻¹d_ij expanded; prefactor |B|^{-½}.
bool pair_q(const gp::GpModel& model, MomentWorkspace& ws, int a, int b, double log_amp) {
  const auto& le = model.hyper().log_ell;
  const Index D = ws.Sig.rows();
  ws.wa = (-2.0 * le.row(a).transpose().array()).exp();  // Λ_a⁻¹
  ws.wb = (-2.0 * le.row(b).transpose().array()).exp();  // Λ_b⁻¹
  ws.t = (ws.wa + ws.wb).cwiseSqrt();                    // T^½
  ws.h = ws.wa.cwiseProduct(ws.wb).cwiseQuotient(ws.wa + ws.wb);
  ws.wa.array() /= ws.t.array();
  ws.wb.array() /= ws.t.array();
  if (!factor_scaled(ws, ws.t)) return false;
  const double lp = log_amp - 0.5 * log_det_llt(ws);
  ws.Ainv.setIdentity();
  ws.llt.solveInPlace(ws.Ainv);
  for (Index c = 0; c < D; ++c)
    for (Index r = 0; r < D; ++r) ws.G(r, c) = (r == c ? ws.h(r) : 0.0) - ws.wa(r) * ws.Ainv(r, c) * ws.wb(c);

  const Index N = ws.nu.rows();
  ws.W.noalias() = ws.wa.asDiagonal() * ws.nu.transpose();
  ws.llt.matrixL().solveInPlace(ws.W);
  for (Index i = 0; i < N; ++i)
    ws.f(i) = -0.5 * (ws.nu.row(i).array().square() * ws.h.transpose().array()).sum() -
              0.5 * ws.W.col(i).squaredNorm();
  if (a == b) {
    ws.g = ws.f;
  } else {
    ws.W.noalias() = ws.wb.asDiagonal() * ws.nu.transpose();
    ws.llt.matrixL().solveInPlace(ws.W);
    for (Index j = 0; j < N; ++j)
      ws.g(j) = -0.5 * (ws.nu.row(j).array().square() * ws.h.transpose().array()).sum() -
                0.5 * ws.W.col(j).squaredNorm();
  }
  ws.P.noalias() = ws.nu * ws.G;
  ws.Q.noalias() = ws.P * ws.nu.transpose();
  ws.Q.colwise() += ws.f;
  ws.Q.rowwise() += ws.g.transpose();
  ws.Q.array() = (ws.Q.array().min(0.0) + lp).exp();
  return true;
}

}  // namespace

MomentStatus moments(const gp::GpModel& model, MomentWorkspace& ws,
                     const Eigen::Ref<const Eigen::VectorXd>& mu,
                     const Eigen::Ref<const Eigen::MatrixXd>& Sigma, bool with_noise,
                     Eigen::Ref<Eigen::VectorXd> M, Eigen::Ref<Eigen::MatrixXd> V,
                     Eigen::Ref<Eigen::MatrixXd> C) {
  // Boundary checks without building strings on the success path (no allocation).
  if (!ws.fits(model)) throw Error("moments: workspace was built for a model of other dimensions");
  const int D = model.d(), E = model.e();
  if (mu.size() != D || Sigma.rows() != D || Sigma.cols() != D)
    throw Error("moments: mu must have D entries and Sigma must be D×D");
  if (M.size() != E || V.rows() != E || V.cols() != E || C.rows() != D || C.cols() != E)
    throw Error("moments: outputs must be M (E), V (E×E) and C (D×E)");

  MomentStatus st;
  if (!mu.allFinite() || !Sigma.allFinite()) {
    st.code = MomentCode::non_finite_input;
    return st;
  }
  ws.Sig = Sigma;
  for (int j = 0; j < D; ++j)
    for (int i = 0; i < j; ++i) ws.Sig(i, j) = ws.Sig(j, i) = 0.5 * (ws.Sig(i, j) + ws.Sig(j, i));
  ws.nu = model.inputs();
  ws.nu.rowwise() -= mu.transpose();

  const bool shared = ws.use_shared_geometry && model.shared_length_scales();
  const auto& beta = model.beta();

  // ---- (MM1)–(MM3) ----
  for (int a = 0; a < E; ++a) {
    if ((a == 0 || !shared) && !mean_geometry(model, ws, a)) {
      st.code = MomentCode::input_not_psd;
      return st;
    }
    if (ws.g.maxCoeff() < kSupportFloor) ++st.out_of_support;
    ws.q.col(a) = model.signal_var(a) * ws.g;
    mean_and_cov(model, ws, a);
  }

  // ---- (MM4')–(MM6) ----
  auto finish_diag = [&](int a, double trace_iKQ) {
    double ev = model.signal_var(a) - trace_iKQ;  // E_x[var_a(x)]
    if (ev < 0.0) {
      ev = 0.0;
      ++st.clamped_variances;
    }
    ws.Vw(a, a) += ev + (with_noise ? model.noise_var(a) : 0.0);
  };
  if (shared) {
    if (!pair_q(model, ws, 0, 0, 0.0)) {  // unit-amplitude Q̂, shared by all pairs
      st.code = MomentCode::input_not_psd;
      return st;
    }
    for (int b = 0; b < E; ++b) ws.Qbeta.col(b).noalias() = ws.Q * beta.col(b);
    for (int a = 0; a < E; ++a) {
      const double sa = model.signal_var(a);
      for (int b = a; b < E; ++b) {
        ws.Vw(a, b) = sa * model.signal_var(b) * beta.col(a).dot(ws.Qbeta.col(b)) - ws.Mc(a) * ws.Mc(b);
        ws.Vw(b, a) = ws.Vw(a, b);
      }
      finish_diag(a, sa * sa * (model.inv_gram(a).array() * ws.Q.array()).sum());
    }
  } else {
    for (int a = 0; a < E; ++a) {
      for (int b = a; b < E; ++b) {
        const double log_amp = 2.0 * (model.hyper().log_sf(a) + model.hyper().log_sf(b));
        if (!pair_q(model, ws, a, b, log_amp)) {
          st.code = MomentCode::input_not_psd;
          return st;
        }
        ws.f.noalias() = ws.Q * beta.col(b);
        ws.Vw(a, b) = beta.col(a).dot(ws.f) - ws.Mc(a) * ws.Mc(b);
        ws.Vw(b, a) = ws.Vw(a, b);
        if (a == b) finish_diag(a, (model.inv_gram(a).array() * ws.Q.array()).sum());
      }
    }
  }

  M = model.mean() + ws.Mc;
  V = ws.Vw;
  C = ws.Cw;
  return st;
}

}  // namespace tandem::filter
