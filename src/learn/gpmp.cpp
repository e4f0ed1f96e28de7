#include "tandem/learn/gpmp.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "tandem/core/error.hpp"
#include "tandem/core/student_t.hpp"
#include "tandem/gp/gp_training.hpp"
#include "tandem/gp/hyper_optimizer.hpp"
#include "tandem/gp/jitter_cholesky.hpp"

namespace tandem::learn {
namespace {

constexpr double kLog2Pi = 1.8378770664093454836;

// Kernel block value and its derivative with respect to log ℓ, for r = t − t' (§4).
struct Block {
  double v, dl;
};
struct Blocks {
  double l2, sf2;
  Block ff(double r) const {
    const double k = sf2 * std::exp(-0.5 * r * r / l2);
    return {k, k * r * r / l2};
  }
  Block fd(double r) const {  // Cov[f(t), f'(t')], r = t − t'
    const Block b = ff(r);
    return {b.v * r / l2, b.v * r / l2 * (r * r / l2 - 2.0)};
  }
  Block dd(double r) const {
    const Block b = ff(r);
    const double g = 1.0 / l2 - r * r / (l2 * l2);
    return {b.v * g, b.dl * g + b.v * (-2.0 / l2 + 4.0 * r * r / (l2 * l2))};
  }
};

// Joint Gram (D5) and, optionally, its derivative with respect to log ℓ.
void build_gram(const GpmpHyper& h, const GpmpObservations& o, Eigen::MatrixXd& K,
                Eigen::MatrixXd* dK_dl) {
  const Eigen::Index np = o.pos_phase.size(), nd = o.vel_phase.size(), n = np + nd;
  const Blocks kb{std::exp(2.0 * h.log_ell), std::exp(2.0 * h.log_sf)};
  K.resize(n, n);
  if (dK_dl) dK_dl->resize(n, n);
  auto put = [&](Eigen::Index i, Eigen::Index j, Block b) {
    K(i, j) = K(j, i) = b.v;
    if (dK_dl) (*dK_dl)(i, j) = (*dK_dl)(j, i) = b.dl;
  };
  for (Eigen::Index j = 0; j < np; ++j) {
    for (Eigen::Index i = j; i < np; ++i) put(i, j, kb.ff(o.pos_phase(i) - o.pos_phase(j)));
    // Lower-left block (velocity rows, position columns) = k_df(td_i, tp_j) = k_fd(tp_j, td_i).
    for (Eigen::Index i = 0; i < nd; ++i) put(np + i, j, kb.fd(o.pos_phase(j) - o.vel_phase(i)));
  }
  for (Eigen::Index j = 0; j < nd; ++j)
    for (Eigen::Index i = j; i < nd; ++i)
      put(np + i, np + j, kb.dd(o.vel_phase(i) - o.vel_phase(j)));
}

void add_noise(const GpmpHyper& h, const GpmpObservations& o, Eigen::MatrixXd& K) {
  const Eigen::Index np = o.pos_phase.size(), nd = o.vel_phase.size();
  const double sy2 = std::exp(2.0 * h.log_sn_pos), sd2 = std::exp(2.0 * h.log_sn_vel);
  K.diagonal().head(np).array() += sy2 / o.pos_weight.array();
  K.diagonal().tail(nd).array() += sd2 / o.vel_weight.array();
}

Eigen::VectorXd centred_targets(const GpmpObservations& o, double m0) {
  Eigen::VectorXd y(o.size());
  y << (o.pos_value.array() - m0).matrix(), o.vel_value;
  return y;
}

void check_observations(const GpmpObservations& o) {
  require(o.pos_phase.size() == o.pos_value.size() && o.pos_phase.size() == o.pos_weight.size() &&
              o.vel_phase.size() == o.vel_value.size() && o.vel_phase.size() == o.vel_weight.size(),
          "GPMP: observation vectors of different lengths");
  require(o.size() > 0, "GPMP: no observations");
  require(o.pos_phase.allFinite() && o.pos_value.allFinite() && o.vel_phase.allFinite() &&
              o.vel_value.allFinite(),
          "GPMP: observations contain NaN or Inf");
  require((o.pos_weight.array() > 0).all() && (o.vel_weight.array() > 0).all(),
          "GPMP: observation weights must be positive");
}

// Linear interpolation of column c of `values` at phase s, on the sorted phases `ph`.
double interp(const Eigen::VectorXd& ph, const Eigen::MatrixXd& values, Eigen::Index c, double s) {
  const Eigen::Index T = ph.size();
  if (s <= ph(0)) return values(0, c);
  if (s >= ph(T - 1)) return values(T - 1, c);
  const auto it = std::upper_bound(ph.data(), ph.data() + T, s);
  const Eigen::Index k = (it - ph.data()) - 1;
  const double u = (s - ph(k)) / (ph(k + 1) - ph(k));
  return (1.0 - u) * values(k, c) + u * values(k + 1, c);
}

// Curb exponent of the hyper-parameter penalties (as gp::GpTrainOptions::curb_power).
constexpr int kCurbPower = 30;
double curb(double v, double centre, double width, double* dv) {
  return gp::curb_penalty(v, centre, width, kCurbPower, dv);
}

}  // namespace

Eigen::MatrixXd gpmp_gram(const GpmpHyper& h, const GpmpObservations& obs, bool with_noise) {
  check_observations(obs);
  Eigen::MatrixXd K;
  build_gram(h, obs, K, nullptr);
  if (with_noise) add_noise(h, obs, K);
  return K;
}

double gpmp_nlml(const GpmpHyper& h, double m0, const GpmpObservations& o, const GpmpScatter& sc,
                 Eigen::Vector4d* grad) {
  Eigen::MatrixXd K, dK;
  build_gram(h, o, K, grad ? &dK : nullptr);
  Eigen::MatrixXd Kt = K;
  add_noise(h, o, Kt);
  Eigen::MatrixXd W;
  double nlml = gp::gram_nlml(Kt, centred_targets(o, m0), grad ? &W : nullptr);
  if (!std::isfinite(nlml)) return nlml;
  const double sy2 = std::exp(2.0 * h.log_sn_pos), sd2 = std::exp(2.0 * h.log_sn_vel);
  nlml += 0.5 * sc.extra_pos * (kLog2Pi + std::log(sy2)) + 0.5 * sc.log_w_pos + 0.5 * sc.ss_pos / sy2;
  nlml += 0.5 * sc.extra_vel * (kLog2Pi + std::log(sd2)) + 0.5 * sc.log_w_vel + 0.5 * sc.ss_vel / sd2;
  if (grad) {
    const Eigen::Index np = o.pos_phase.size(), nd = o.vel_phase.size();
    (*grad)(0) = -0.5 * W.cwiseProduct(dK).sum();
    (*grad)(1) = -W.cwiseProduct(K).sum();
    (*grad)(2) = -sy2 * (W.diagonal().head(np).array() / o.pos_weight.array()).sum() +
                 sc.extra_pos - sc.ss_pos / sy2;
    (*grad)(3) = -sd2 * (W.diagonal().tail(nd).array() / o.vel_weight.array()).sum() +
                 sc.extra_vel - sc.ss_vel / sd2;
  }
  return nlml;
}

GpmpDof::GpmpDof(const GpmpHyper& hyper, double m0, GpmpObservations obs)
    : hyper_(hyper), m0_(m0), obs_(std::move(obs)) {
  check_observations(obs_);
  require(std::isfinite(m0_) && std::isfinite(hyper_.log_ell) && std::isfinite(hyper_.log_sf) &&
              std::isfinite(hyper_.log_sn_pos) && std::isfinite(hyper_.log_sn_vel),
          "GPMP: non-finite hyper-parameters");
  Eigen::MatrixXd K;
  build_gram(hyper_, obs_, K, nullptr);
  add_noise(hyper_, obs_, K);
  gp::JitterCholesky fac = gp::jitter_cholesky(K);
  require(fac.ok, "GPMP: Gram matrix not positive definite even with jitter");
  jitter_ = fac.jitter;
  alpha_ = fac.llt.solve(centred_targets(obs_, m0_));
  L_ = fac.llt.matrixL();
}

double GpmpDof::pos_noise_var() const { return std::exp(2.0 * hyper_.log_sn_pos); }
double GpmpDof::vel_noise_var() const { return std::exp(2.0 * hyper_.log_sn_vel); }

PhasePrediction GpmpDof::predict(double s) const {
  const Eigen::Index np = obs_.pos_phase.size(), nd = obs_.vel_phase.size(), n = np + nd;
  const Blocks kb{std::exp(2.0 * hyper_.log_ell), std::exp(2.0 * hyper_.log_sf)};
  // Columns of Cov[observations, (f(s), f'(s))]:
  //   k_p = [k_ff(t_i, s); k_df(t^d_j, s)],  k_v = [k_fd(t_i, s); k_dd(t^d_j, s)]   (D6), (D7)
  Eigen::MatrixXd kpv(n, 2);
  for (Eigen::Index i = 0; i < np; ++i) {
    const double r = obs_.pos_phase(i) - s;
    kpv(i, 0) = kb.ff(r).v;
    kpv(i, 1) = kb.fd(r).v;
  }
  for (Eigen::Index j = 0; j < nd; ++j) {
    const double r = obs_.vel_phase(j) - s;
    kpv(np + j, 0) = -kb.fd(r).v;
    kpv(np + j, 1) = kb.dd(r).v;
  }
  PhasePrediction p;
  p.pos = m0_ + kpv.col(0).dot(alpha_);
  p.vel = kpv.col(1).dot(alpha_);
  const Eigen::MatrixXd v = L_.triangularView<Eigen::Lower>().solve(kpv);
  p.pos_var = std::max(0.0, kb.sf2 - v.col(0).squaredNorm());
  p.vel_var = std::max(0.0, kb.sf2 / kb.l2 - v.col(1).squaredNorm());
  p.pos_vel_cov = -v.col(0).dot(v.col(1));  // (D8): prior covariance 0
  return p;
}

std::string GpmpOptions::validate() const {
  if (grid != 0 && grid < 3) return "grid must be 0 (automatic) or at least 3";
  if (restarts < 1 || max_iterations < 1) return "restarts and max_iterations must be >= 1";
  if (!(snr_max > 1.0)) return "snr_max must be > 1";
  if (max_condition_points < 3) return "max_condition_points must be >= 3";
  return "";
}

MovementPrimitive MovementPrimitive::fit(const std::vector<io::Demonstration>& demos,
                                         const GpmpOptions& options, GpmpReport* report) {
  const std::string bad = options.validate();
  require(bad.empty(), "GPMP options: " + bad);
  require(!demos.empty(), "GPMP: no demonstrations");
  const auto& names = demos.front().dofs;
  std::vector<int> lengths;
  double duration = 0.0;
  for (const auto& d : demos) {
    require(d.dofs == names, "GPMP: " + d.source + " has other degrees of freedom than " +
                                 demos.front().source);
    require(d.samples() >= 3 && d.duration() > 0.0 && d.position.rows() == d.samples() &&
                d.velocity.rows() == d.samples() && d.position.allFinite() && d.velocity.allFinite(),
            "GPMP: " + d.source + " is not a valid demonstration");
    lengths.push_back(d.samples());
    duration += d.duration();
  }
  std::nth_element(lengths.begin(), lengths.begin() + lengths.size() / 2, lengths.end());
  const int G = options.grid ? options.grid : std::clamp(lengths[lengths.size() / 2], 3, 200);
  const auto R = static_cast<double>(demos.size());

  MovementPrimitive mp;
  mp.names_ = names;
  mp.duration_ = duration / R;
  mp.n_demos_ = static_cast<int>(demos.size());
  mp.options_ = options;
  if (report) *report = GpmpReport{G, {}, {}};

  const Eigen::VectorXd grid = Eigen::VectorXd::LinSpaced(G, 0.0, 1.0);
  std::vector<Eigen::VectorXd> phases;
  for (const auto& d : demos) phases.push_back(d.time / d.duration());

  for (int c = 0; c < static_cast<int>(names.size()); ++c) {
    // Resample every demonstration onto the grid and collapse (see the file comment).
    Eigen::MatrixXd P(G, demos.size()), V(G, demos.size());
    for (size_t r = 0; r < demos.size(); ++r)
      for (int g = 0; g < G; ++g) {
        P(g, static_cast<Eigen::Index>(r)) = interp(phases[r], demos[r].position, c, grid(g));
        V(g, static_cast<Eigen::Index>(r)) =
            interp(phases[r], demos[r].velocity, c, grid(g)) * demos[r].duration();
      }
    GpmpObservations obs;
    obs.pos_phase = grid;
    obs.pos_value = P.rowwise().mean();
    obs.pos_weight = Eigen::VectorXd::Constant(G, R);
    GpmpScatter sc;
    sc.extra_pos = G * (R - 1.0);
    sc.log_w_pos = G * std::log(R);
    sc.ss_pos = (P.colwise() - obs.pos_value).squaredNorm();
    if (options.use_velocity) {
      obs.vel_phase = grid;
      obs.vel_value = V.rowwise().mean();
      obs.vel_weight = Eigen::VectorXd::Constant(G, R);
      sc.extra_vel = sc.extra_pos;
      sc.log_w_vel = sc.log_w_pos;
      sc.ss_vel = (V.colwise() - obs.vel_value).squaredNorm();
    }
    const double m0 = obs.pos_value.mean();
    double sy = std::sqrt((P.array() - m0).square().mean());
    if (!(sy > 1e-9)) sy = 1e-3;
    double sv = std::sqrt(V.array().square().mean());
    if (!(sv > 1e-9)) sv = sy;
    const double sn_pos0 = sc.extra_pos > 0 ? std::sqrt(sc.ss_pos / sc.extra_pos) + 1e-3 * sy : 0.1 * sy;
    const double sn_vel0 = sc.extra_vel > 0 ? std::sqrt(sc.ss_vel / sc.extra_vel) + 1e-3 * sv : 0.1 * sv;

    const double w_snr = std::log(options.snr_max), w_ell = std::log(100.0);
    auto unpack = [](const Eigen::VectorXd& th) {
      return GpmpHyper{th(0), th(1), th(2), th(3)};
    };
    auto objective = [&](const Eigen::VectorXd& th, Eigen::VectorXd& g) -> double {
      Eigen::Vector4d g4;
      double v = gpmp_nlml(unpack(th), m0, obs, sc, &g4);
      if (!std::isfinite(v)) return v;
      g.resize(4);
      for (int i = 0; i < 4; ++i) g(i) = g4(i);  // (element-wise: avoids a GCC 12 AVX-512 false positive)
      double dv;
      v += curb(th(0), std::log(0.1), w_ell, &dv);
      g(0) += dv;
      v += curb(th(1) - th(2), 0.0, w_snr, &dv);
      g(1) += dv;
      g(2) -= dv;
      if (options.use_velocity) {
        v += curb(th(1) - th(0) - th(3), 0.0, w_snr, &dv);
        g(1) += dv;
        g(0) -= dv;
        g(3) -= dv;
      }
      return v;
    };
    std::vector<Eigen::VectorXd> starts;
    const double ells[] = {0.1, 0.03, 0.3, 0.01, 1.0};
    for (int r = 0; r < options.restarts; ++r) {
      Eigen::VectorXd th(4);
      th << std::log(ells[r % 5]), std::log(sy), std::log(sn_pos0), std::log(sn_vel0);
      starts.push_back(th);
    }
    gp::MinimizeOptions mo;
    mo.max_iterations = options.max_iterations;
    const gp::MinimizeResult res = gp::minimize_lbfgs(objective, starts, mo);
    require(res.ok, "GPMP: no finite likelihood for degree of freedom '" + names[static_cast<size_t>(c)] + "'");
    const GpmpHyper h = unpack(res.x);
    if (report) {
      report->nlml.push_back(gpmp_nlml(h, m0, obs, sc, nullptr));
      report->evaluations.push_back(res.evaluations);
    }
    mp.dofs_.emplace_back(h, m0, std::move(obs));
  }
  return mp;
}

MovementPrimitive MovementPrimitive::condition_on(const io::Demonstration& demo) const {
  require(demo.dofs == names_, "GPMP: " + demo.source + " has other degrees of freedom");
  require(demo.samples() >= 3 && demo.duration() > 0.0 && demo.position.allFinite() &&
              demo.velocity.allFinite(),
          "GPMP: " + demo.source + " is not a valid demonstration");
  const int T = demo.samples();
  const int n = std::min(T, options_.max_condition_points);
  std::vector<Eigen::Index> idx(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i)
    idx[static_cast<size_t>(i)] = static_cast<Eigen::Index>(std::llround(
        static_cast<double>(i) * (T - 1) / std::max(1, n - 1)));
  MovementPrimitive out;
  out.names_ = names_;
  out.duration_ = demo.duration();
  out.n_demos_ = 1;
  out.options_ = options_;
  for (int c = 0; c < n_dof(); ++c) {
    GpmpObservations o;
    o.pos_phase.resize(n);
    o.pos_value.resize(n);
    o.pos_weight = Eigen::VectorXd::Ones(n);
    for (int i = 0; i < n; ++i) {
      o.pos_phase(i) = demo.time(idx[static_cast<size_t>(i)]) / demo.duration();
      o.pos_value(i) = demo.position(idx[static_cast<size_t>(i)], c);
    }
    if (dofs_[static_cast<size_t>(c)].observations().vel_phase.size() > 0) {
      o.vel_phase = o.pos_phase;
      o.vel_weight = o.pos_weight;
      o.vel_value.resize(n);
      for (int i = 0; i < n; ++i)
        o.vel_value(i) = demo.velocity(idx[static_cast<size_t>(i)], c) * demo.duration();
    }
    const GpmpDof& prior = dofs_[static_cast<size_t>(c)];
    out.dofs_.emplace_back(prior.hyper(), prior.prior_mean(), std::move(o));
  }
  return out;
}

double MovementPrimitive::band_half_width(int c, double s, double level) const {
  require(c >= 0 && c < n_dof(), "GPMP: degree of freedom out of range");
  require(level > 0.0 && level < 1.0, "GPMP: band level must be in (0, 1)");
  const GpmpDof& g = dofs_[static_cast<size_t>(c)];
  const double var = g.predict(s).pos_var;
  const double p = 0.5 + 0.5 * level;
  if (n_demos_ < 2) return student_t_quantile(p, 1001) * std::sqrt(var + g.pos_noise_var());
  const double R = n_demos_;
  return student_t_quantile(p, n_demos_ - 1) * std::sqrt(var + g.pos_noise_var() * R / (R - 1.0));
}

Retrieval MovementPrimitive::retrieve(int K) const {
  require(K >= 2, "GPMP retrieve: K must be at least 2");
  const int nd = n_dof();
  Retrieval r;
  r.phase = Eigen::VectorXd::LinSpaced(K, 0.0, 1.0);
  r.time = r.phase * duration_;
  r.pos.resize(K, nd);
  r.pos_var.resize(K, nd);
  r.vel.resize(K, nd);
  r.vel_var.resize(K, nd);
  r.pos_vel_cov.resize(K, nd);
  r.pos_noise_var.resize(nd);
  r.band95.resize(K, nd);
  for (int c = 0; c < nd; ++c) {
    const GpmpDof& g = dofs_[static_cast<size_t>(c)];
    r.pos_noise_var(c) = g.pos_noise_var();
    for (int k = 0; k < K; ++k) {
      const PhasePrediction p = g.predict(r.phase(k));
      r.pos(k, c) = p.pos;
      r.pos_var(k, c) = p.pos_var;
      r.vel(k, c) = p.vel / duration_;
      r.vel_var(k, c) = p.vel_var / (duration_ * duration_);
      r.pos_vel_cov(k, c) = p.pos_vel_cov / duration_;
      r.band95(k, c) = band_half_width(c, r.phase(k));
    }
  }
  return r;
}

}  // namespace tandem::learn
