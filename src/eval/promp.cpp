#include "tandem/eval/promp.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>

#include "tandem/core/error.hpp"

namespace tandem::eval {
namespace {

constexpr double kLog2Pi = 1.8378770664093454836;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// (I1)–(I3) with H = [I_P ⊗ ψᵀ, 0]: HΣ is P rows of ψᵀΣ[block p, :], S = HΣHᵀ + R,
// μ += (HΣ)ᵀ S⁻¹ r, Σ −= AᵀA with A = L⁻¹HΣ (L = chol S). Returns log N(y | Hμ, S), or NaN
// (belief untouched) when S is not PD. Allocation-free given scratch of the right sizes
// (HS, A: P×n_w; S: P×P; r, v: P; llt: P).
double kalman_update(int B, int P, const Eigen::VectorXd& psi,
                     const Eigen::Ref<const Eigen::VectorXd>& y, const Eigen::MatrixXd& R,
                     Eigen::VectorXd& mean, Eigen::MatrixXd& cov, Eigen::MatrixXd& HS,
                     Eigen::MatrixXd& A, Eigen::MatrixXd& S, Eigen::VectorXd& r, Eigen::VectorXd& v,
                     Eigen::LLT<Eigen::MatrixXd>& llt) {
  for (int p = 0; p < P; ++p) {
    HS.row(p).noalias() = psi.transpose() * cov.middleRows(p * B, B);
    r(p) = y(p) - psi.dot(mean.segment(p * B, B));
  }
  for (int p = 0; p < P; ++p)
    for (int q = 0; q <= p; ++q)
      S(p, q) = S(q, p) = 0.5 * (HS.row(p).segment(q * B, B).dot(psi) +
                                 HS.row(q).segment(p * B, B).dot(psi) + R(p, q) + R(q, p));
  llt.compute(S);
  if (llt.info() != Eigen::Success) return kNaN;
  double logdet = 0.0;
  for (int p = 0; p < P; ++p) {
    const double l = llt.matrixLLT()(p, p);
    if (!(l > 0.0) || !std::isfinite(l)) return kNaN;
    logdet += 2.0 * std::log(l);
  }
  v = r;
  llt.solveInPlace(v);
  A = HS;
  llt.matrixL().solveInPlace(A);
  mean.noalias() += HS.transpose() * v;
  cov.noalias() -= A.transpose() * A;
  return -0.5 * (P * kLog2Pi + logdet + r.dot(v));
}

// ψᵀ C ψ for a B×B block, without temporaries.
double quad(const Eigen::VectorXd& psi, const Eigen::Ref<const Eigen::MatrixXd>& C) {
  double acc = 0.0;
  for (Eigen::Index j = 0; j < C.cols(); ++j) acc += psi(j) * C.col(j).dot(psi);
  return acc;
}

}  // namespace

// ---- basis ------------------------------------------------------------------------------------

PrompBasis::PrompBasis(int B, double width) : B_(B), width_(width) {
  require(B >= 2, "ProMP basis: need at least 2 basis functions, got " + std::to_string(B));
  require(std::isfinite(width) && width > 0.0, "ProMP basis: width must be positive and finite");
  const double h = width / (B - 1);
  h2_ = h * h;
}

void PrompBasis::eval(double z, Eigen::Ref<Eigen::VectorXd> out) const {
  double emax = -std::numeric_limits<double>::infinity();
  for (int i = 0; i < B_; ++i) {
    const double d = z - static_cast<double>(i) / (B_ - 1);
    out(i) = -0.5 * d * d / h2_;
    emax = std::max(emax, out(i));
  }
  double sum = 0.0;
  for (int i = 0; i < B_; ++i) sum += (out(i) = std::exp(out(i) - emax));
  out /= sum;
}

Eigen::MatrixXd PrompBasis::matrix(const Eigen::VectorXd& z) const {
  Eigen::MatrixXd Phi(z.size(), B_);
  Eigen::VectorXd row(B_);
  for (Eigen::Index j = 0; j < z.size(); ++j) {
    eval(z(j), row);
    Phi.row(j) = row.transpose();
  }
  return Phi;
}

// ---- options ----------------------------------------------------------------------------------

std::string PrompOptions::validate() const {
  if (basis < 2) return "basis must be at least 2";
  if (!(std::isfinite(width) && width > 0.0)) return "width must be positive and finite";
  if (!(std::isfinite(ridge) && ridge >= 0.0)) return "ridge must be non-negative and finite";
  if (!(std::isfinite(shrinkage) && shrinkage > 0.0))
    return "shrinkage must be positive and finite (Σ_w must be positive definite)";
  return {};
}

std::string PrompOnlineOptions::validate() const {
  if (!(std::isfinite(known_duration) && known_duration >= 0.0))
    return "known_duration must be 0 (estimate the phase) or positive";
  if (known_duration > 0.0) {
    if (!(std::isfinite(noise_scale) && noise_scale > 0.0)) return "noise_scale must be positive";
    return {};
  }
  if (grid < 1) return "grid must be at least 1";
  if (!(std::isfinite(min_scaling) && min_scaling >= 0.0 && std::isfinite(max_scaling) &&
        max_scaling >= 0.0))
    return "scalings must be non-negative and finite (0: from the demonstrations)";
  if (min_scaling > 0.0 && max_scaling > 0.0 && max_scaling < min_scaling)
    return "max_scaling must not be below min_scaling";
  if (!(std::isfinite(scaling_margin) && scaling_margin >= 1.0)) return "scaling_margin must be >= 1";
  if (!(std::isfinite(noise_scale) && noise_scale > 0.0)) return "noise_scale must be positive";
  return {};
}

// ---- model ------------------------------------------------------------------------------------

Eigen::MatrixXd Promp::fit_weights(const PrompBasis& basis, const Eigen::VectorXd& phase,
                                   const Eigen::MatrixXd& Y, double ridge) {
  require(phase.size() == Y.rows(), "ProMP fit: phase and trajectory lengths differ");
  const Eigen::MatrixXd Phi = basis.matrix(phase);
  Eigen::MatrixXd G = Phi.transpose() * Phi;
  G.diagonal().array() += ridge;
  return G.ldlt().solve(Phi.transpose() * Y);
}

Promp::Promp(PrompBasis basis, int P, int Q, Eigen::VectorXd weight_mean,
             Eigen::MatrixXd weight_cov, Eigen::VectorXd noise_var, double mean_duration)
    : basis_(basis), P_(P), Q_(Q), mu_(std::move(weight_mean)), Sigma_(std::move(weight_cov)),
      noise_(std::move(noise_var)), T_(mean_duration) {
  require(P >= 1 && Q >= 1, "ProMP: need at least one human and one robot DoF");
  const Eigen::Index nw = static_cast<Eigen::Index>(basis_.size()) * (P + Q);
  require(mu_.size() == nw, "ProMP: weight mean must have B(P+Q) entries");
  require(Sigma_.rows() == nw && Sigma_.cols() == nw, "ProMP: weight covariance must be n_w×n_w");
  require(noise_.size() == P + Q, "ProMP: need one noise variance per DoF");
  require(mu_.allFinite() && Sigma_.allFinite() && noise_.allFinite(), "ProMP: non-finite parameter");
  require((noise_.array() > 0.0).all(), "ProMP: noise variances must be positive");
  require(std::isfinite(T_) && T_ > 0.0, "ProMP: mean duration must be positive");
  require(Sigma_.isApprox(Sigma_.transpose(), 1e-12), "ProMP: weight covariance must be symmetric");
  for (int d = 0; d < P; ++d) hnames_.push_back("h" + std::to_string(d));
  for (int d = 0; d < Q; ++d) rnames_.push_back("r" + std::to_string(d));
}

Promp Promp::fit(const std::vector<io::Demonstration>& human, const std::vector<io::Demonstration>& robot,
                 const PrompOptions& options) {
  const std::string bad = options.validate();
  require(bad.empty(), "ProMP options: " + bad);
  require(human.size() == robot.size(), "ProMP fit: need as many human as robot demonstrations");
  const int R = static_cast<int>(human.size());
  require(R >= 2, "ProMP fit: need at least 2 demonstration pairs");
  Promp m;
  m.basis_ = PrompBasis(options.basis, options.width);
  m.P_ = human[0].n_dof();
  m.Q_ = robot[0].n_dof();
  m.hnames_ = human[0].dofs;
  m.rnames_ = robot[0].dofs;
  require(m.P_ >= 1 && m.Q_ >= 1, "ProMP fit: need at least one human and one robot DoF");
  const int B = options.basis, nd = m.P_ + m.Q_, nw = B * nd;
  Eigen::MatrixXd W(nw, R);
  Eigen::VectorXd ss = Eigen::VectorXd::Zero(nd);
  double n_total = 0.0;
  m.durations_.resize(R);
  for (int i = 0; i < R; ++i) {
    const io::Demonstration& h = human[static_cast<size_t>(i)];
    const io::Demonstration& r = robot[static_cast<size_t>(i)];
    const std::string where = "ProMP fit: pair " + std::to_string(i + 1) + " (" + h.source + ")";
    require(h.dofs == m.hnames_ && r.dofs == m.rnames_, where + ": DoF names differ from pair 1");
    require(h.samples() >= 2 && h.samples() == r.samples(),
            where + ": human and robot need the same number (≥ 2) of samples");
    require(h.time.isApprox(r.time, 1e-12) || (h.time - r.time).cwiseAbs().maxCoeff() < 1e-12,
            where + ": human and robot sample times differ");
    require(h.position.allFinite() && r.position.allFinite() && h.time.allFinite(),
            where + ": non-finite value");
    const double T = h.duration();
    require(T > 0.0, where + ": duration must be positive");
    m.durations_(i) = T;
    Eigen::MatrixXd Y(h.samples(), nd);
    Y << h.position, r.position;
    const Eigen::VectorXd z = h.time / T;
    const Eigen::MatrixXd Wi = fit_weights(m.basis_, z, Y, options.ridge);
    W.col(i) = Eigen::Map<const Eigen::VectorXd>(Wi.data(), nw);
    ss += (Y - m.basis_.matrix(z) * Wi).colwise().squaredNorm().transpose();
    n_total += h.samples();
  }
  m.T_ = m.durations_.mean();
  m.mu_ = W.rowwise().mean();
  const Eigen::MatrixXd Wc = W.colwise() - m.mu_;
  m.Sigma_ = (Wc * Wc.transpose()) / (R - 1);
  const double tr = m.Sigma_.trace() / nw;
  m.Sigma_.diagonal().array() += options.shrinkage * (tr > 0.0 ? tr : 1.0);
  // Exactly representable trajectories would give zero residuals: floor the noise.
  m.noise_ = (ss / n_total).cwiseMax(1e-12);
  return m;
}

// ---- conditioning -----------------------------------------------------------------------------

double promp_condition(const Promp& model, double z, const Eigen::Ref<const Eigen::VectorXd>& y,
                       const Eigen::Ref<const Eigen::MatrixXd>& R, Eigen::VectorXd& mean,
                       Eigen::MatrixXd& cov) {
  const int P = model.human_dof(), B = model.basis().size(), nw = model.n_weights();
  require(y.size() == P && R.rows() == P && R.cols() == P, "ProMP condition: y must be dim P, R P×P");
  require(mean.size() == nw && cov.rows() == nw && cov.cols() == nw,
          "ProMP condition: belief must be dim n_w");
  if (!std::isfinite(z) || !y.allFinite() || !R.allFinite()) return kNaN;
  Eigen::VectorXd psi(B);
  model.basis().eval(z, psi);
  Eigen::MatrixXd HS(P, nw), A(P, nw), S(P, P);
  Eigen::VectorXd r(P), v(P);
  Eigen::LLT<Eigen::MatrixXd> llt(P);
  const Eigen::MatrixXd Rm = R;
  return kalman_update(B, P, psi, y, Rm, mean, cov, HS, A, S, r, v, llt);
}

void promp_trajectory_at(const Promp& model, const Eigen::VectorXd& mean, const Eigen::MatrixXd& cov,
                         double z, bool with_noise, Eigen::VectorXd& out_mean,
                         Eigen::VectorXd& out_var) {
  const int B = model.basis().size(), nd = model.human_dof() + model.robot_dof();
  require(mean.size() == model.n_weights() && cov.rows() == model.n_weights(),
          "ProMP trajectory: belief must be dim n_w");
  Eigen::VectorXd psi(B);
  model.basis().eval(z, psi);
  out_mean.resize(nd);
  out_var.resize(nd);
  for (int d = 0; d < nd; ++d) {
    out_mean(d) = psi.dot(mean.segment(d * B, B));
    out_var(d) = quad(psi, cov.block(d * B, d * B, B, B)) + (with_noise ? model.noise_var()(d) : 0.0);
  }
}

// ---- online -----------------------------------------------------------------------------------

PrompOnline::PrompOnline(const Promp& model, const PrompOnlineOptions& options)
    : model_(&model), opt_(options) {
  const std::string bad = options.validate();
  require(bad.empty(), "ProMP online options: " + bad);
  const int P = model.human_dof(), B = model.basis().size(), nw = model.n_weights();
  if (options.known_duration > 0.0) {
    durations_ = Eigen::VectorXd::Constant(1, options.known_duration);
    alpha_ = durations_ / model.mean_duration();
  } else {
    const int G = options.grid;
    alpha_.resize(G);
    const bool from_demos = options.min_scaling == 0.0 || options.max_scaling == 0.0;
    require(!from_demos || model.durations().size() > 0,
            "ProMP online: this model has no training durations; give min_scaling and max_scaling");
    const double lo = options.min_scaling > 0.0
                          ? options.min_scaling
                          : model.durations().minCoeff() / model.mean_duration() / options.scaling_margin;
    const double hi = options.max_scaling > 0.0
                          ? options.max_scaling
                          : model.durations().maxCoeff() / model.mean_duration() * options.scaling_margin;
    require(hi >= lo, "ProMP online: max_scaling must not be below min_scaling");
    const double a = std::log(lo), b = std::log(hi);
    for (int g = 0; g < G; ++g)
      alpha_(g) = G == 1 ? std::exp(0.5 * (a + b)) : std::exp(a + (b - a) * g / (G - 1));
    durations_ = alpha_ * model.mean_duration();
  }
  const int G = static_cast<int>(alpha_.size());
  mean_.assign(static_cast<size_t>(G), model.weight_mean());
  cov_.assign(static_cast<size_t>(G), model.weight_cov());
  loglik_ = Eigen::VectorXd::Zero(G);
  R_base_ = options.noise_scale * model.noise_var().head(P);
  R_ = R_base_.asDiagonal();
  psi_.resize(B);
  r_.resize(P);
  v_.resize(P);
  HS_.resize(P, nw);
  A_.resize(P, nw);
  S_.resize(P, P);
  llt_.compute(Eigen::MatrixXd::Identity(P, P));  // sizes the factor (and sets its status)
}

void PrompOnline::reset() {
  for (size_t g = 0; g < mean_.size(); ++g) {
    mean_[g] = model_->weight_mean();
    cov_[g] = model_->weight_cov();
  }
  loglik_.setZero();
  n_obs_ = 0;
  rejected_ = 0;
}

double PrompOnline::phase_of(int g, double t) const {
  return std::min(t / durations_(g), 1.0);
}

bool PrompOnline::observe(double t, const Eigen::Ref<const Eigen::VectorXd>& y,
                          const Eigen::Ref<const Eigen::VectorXd>& extra_var) {
  const int P = model_->human_dof(), B = model_->basis().size();
  require(y.size() == P, "ProMP online: observation must have P entries");
  require(extra_var.size() == 0 || extra_var.size() == P,
          "ProMP online: extra variance must be empty or have P entries");
  if (!std::isfinite(t) || t < 0.0 || !y.allFinite() ||
      (extra_var.size() && !(extra_var.allFinite() && (extra_var.array() >= 0.0).all()))) {
    ++rejected_;
    return false;
  }
  for (int p = 0; p < P; ++p) R_(p, p) = R_base_(p) + (extra_var.size() ? extra_var(p) : 0.0);
  bool any = false;
  for (int g = 0; g < static_cast<int>(alpha_.size()); ++g) {
    model_->basis().eval(phase_of(g, t), psi_);
    const double ll = kalman_update(B, P, psi_, y, R_, mean_[static_cast<size_t>(g)],
                                    cov_[static_cast<size_t>(g)], HS_, A_, S_, r_, v_, llt_);
    if (std::isnan(ll)) {
      ++rejected_;
      continue;
    }
    loglik_(g) += ll;
    any = true;
  }
  if (any) ++n_obs_;
  return any;
}

int PrompOnline::best() const {
  int b = 0;
  for (int g = 1; g < static_cast<int>(alpha_.size()); ++g) {
    const double d = loglik_(g) - loglik_(b);
    if (d > 1e-9 || (d >= -1e-9 && std::abs(std::log(alpha_(g))) < std::abs(std::log(alpha_(b)))))
      b = g;
  }
  return b;
}

void PrompOnline::command(double t, PrompCommand& out) const {
  const int P = model_->human_dof(), Q = model_->robot_dof(), B = model_->basis().size();
  const int g = best();
  const double z = phase_of(g, std::max(t, 0.0));
  model_->basis().eval(z, psi_);
  out.mean.resize(Q);
  out.sd.resize(Q);
  const Eigen::VectorXd& mean = mean_[static_cast<size_t>(g)];
  const Eigen::MatrixXd& cov = cov_[static_cast<size_t>(g)];
  for (int q = 0; q < Q; ++q) {
    const int o = (P + q) * B;
    out.mean(q) = psi_.dot(mean.segment(o, B));
    const double var = quad(psi_, cov.block(o, o, B, B)) +
                       (opt_.band_with_noise ? model_->noise_var()(P + q) : 0.0);
    out.sd(q) = std::sqrt(std::max(var, 0.0));
  }
  out.scaling = alpha_(g);
  out.phase = z;
  out.observations = n_obs_;
}

}  // namespace tandem::eval
