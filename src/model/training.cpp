#include "tandem/model/training.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <memory>

#include <Eigen/Cholesky>
#include <Eigen/SVD>


#include "tandem/core/error.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/filter/tracker.hpp"
#include "tandem/model/point_selection.hpp"

namespace tandem::model {
namespace {

void report(const Progress& p, double f, const std::string& s) {
  if (p) p(std::clamp(f, 0.0, 1.0), s);
}

// A primitive's DoF conditioned on one demonstration (at most `max_points` samples, evenly
// spaced, with velocities when the primitive was fitted with them), evaluated at K phases.
void retrieve_dof(const learn::GpmpDof& prior, const io::Demonstration& d, int c, int K,
                  int max_points, Eigen::Ref<Eigen::VectorXd> pos, Eigen::Ref<Eigen::VectorXd> vel) {
  const int T = d.samples();
  const int n = std::min(T, max_points);
  learn::GpmpObservations o;
  o.pos_phase.resize(n);
  o.pos_value.resize(n);
  o.pos_weight = Eigen::VectorXd::Ones(n);
  const bool with_vel = prior.observations().vel_phase.size() > 0;
  if (with_vel) {
    o.vel_value.resize(n);
    o.vel_weight = o.pos_weight;
  }
  for (int i = 0; i < n; ++i) {
    const auto k = static_cast<Eigen::Index>(std::llround(double(i) * (T - 1) / std::max(1, n - 1)));
    o.pos_phase(i) = d.time(k) / d.duration();
    o.pos_value(i) = d.position(k, c);
    if (with_vel) o.vel_value(i) = d.velocity(k, c) * d.duration();
  }
  if (with_vel) o.vel_phase = o.pos_phase;
  const learn::GpmpDof g(prior.hyper(), prior.prior_mean(), std::move(o));
  for (int k = 0; k < K; ++k) {
    const learn::PhasePrediction p = g.predict(double(k) / (K - 1));
    pos(k) = p.pos;
    vel(k) = p.vel / d.duration();
  }
}

// Targets that do not vary (a joint that never moves, the increments of a rate or a style):
// they are trained as a constant (train_outputs) and are static in the filter (no moment
// matching, filter::GpAdfModel::static_outputs), so the step budget leaves them out.
bool constant_targets(const Eigen::Ref<const Eigen::VectorXd>& y) {
  const double ymean = y.mean();
  return (y.array() - ymean).abs().maxCoeff() <= 1e-12 * (1.0 + std::abs(ymean));
}

// How one output of f or h is trained: its prior mean and the inputs it ignores.
struct OutputSpec {
  bool constant_mean = true;
  std::vector<int> ignored_inputs;
  std::vector<double> ell_floor;
};

gp::GpModel train_outputs(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y, const TrainOptions& o,
                          const std::vector<OutputSpec>& spec, std::vector<double>& nlml,
                          const Progress& progress, double f0, double f1, const std::string& what) {
  const Eigen::Index E = Y.cols();
  gp::GpHyper h{Eigen::MatrixXd(E, X.cols()), Eigen::VectorXd(E), Eigen::VectorXd(E)};
  Eigen::VectorXd mean(E);
  nlml.clear();
  for (Eigen::Index a = 0; a < E; ++a) {
    report(progress, f0 + (f1 - f0) * double(a) / double(E),
           what + " output " + std::to_string(a + 1) + "/" + std::to_string(E));
    const double ymean = Y.col(a).mean();
    if (constant_targets(Y.col(a))) {
      // Constant targets (a joint that never moves): nothing to learn, and the evidence has
      // no optimum (it grows without bound as α, σ_n → 0). Fixed tiny scales instead.
      // The prior mean is the constant itself, so that the centred targets are zero and β = 0:
      // a tiny α with non-zero centred targets would make β ~ y/α² and the moments' variance
      // a cancellation of huge terms (a phase advance Δs = ρ constant over all demonstrations
      // did exactly that).
      const double m = ymean;
      for (Eigen::Index d = 0; d < X.cols(); ++d) {
        const double sd = std::sqrt((X.col(d).array() - X.col(d).mean()).square().mean());
        h.log_ell(a, d) = std::log(sd > 1e-12 ? sd : 1.0);
      }
      h.log_sf(a) = std::log(1e-6 * (1.0 + std::abs(ymean)));
      h.log_sn(a) = h.log_sf(a) - std::log(10.0);
      mean(a) = m;
      const Eigen::VectorXd yc = Y.col(a).array() - m;
      nlml.push_back(gp::se_ard_nlml(X, yc, h.log_ell.row(a).transpose(), h.log_sf(a), h.log_sn(a), nullptr));
      continue;
    }
    gp::GpTrainReport rep;
    gp::GpTrainOptions go = o.gp;
    go.constant_mean = spec[static_cast<size_t>(a)].constant_mean;
    go.ignored_inputs = spec[static_cast<size_t>(a)].ignored_inputs;
    go.ell_floor = spec[static_cast<size_t>(a)].ell_floor;
    const gp::GpModel one = gp::train_gp(X, Y.col(a), go, &rep);
    h.log_ell.row(a) = one.hyper().log_ell.row(0);
    h.log_sf(a) = one.hyper().log_sf(0);
    h.log_sn(a) = one.hyper().log_sn(0);
    mean(a) = one.mean()(0);
    nlml.push_back(rep.nlml.at(0));
  }
  return gp::GpModel(X, Y, std::move(h), std::move(mean));
}

Eigen::MatrixXd rows_of(const Eigen::MatrixXd& A, const std::vector<int>& idx);

// Noise of output a raised to what the GP makes on demonstrations it has not seen: for each
// demonstration g, the GP (same hyper-parameters) on the other demonstrations' points predicts
// g's points; σ_n² ← max(σ_n², τ · mean over points of (residual² − latent variance)), τ the
// residuals' correlation length below. A GP trained
// on few demonstrations explains their points with little noise, and a filter that trusts that
// noise on a new person is over-confident (docs/model.md "Style state").
void calibrate_noise(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y, const std::vector<int>& group,
                     const std::vector<char>& which, gp::GpHyper& h, const Eigen::VectorXd& mean) {
  const Eigen::Index N = X.rows();
  int G = 0;
  for (int g : group) G = std::max(G, g + 1);
  if (G < 3) return;
  for (Eigen::Index a = 0; a < Y.cols(); ++a) {
    if (!which[static_cast<size_t>(a)]) continue;
    const Eigen::VectorXd ell = h.log_ell.row(a).transpose();
    const double sn2 = std::exp(2.0 * h.log_sn(a)), sf2 = std::exp(2.0 * h.log_sf(a));
    double sum = 0.0, sum_means = 0.0;
    long count = 0;
    for (int g = 0; g < G; ++g) {
      std::vector<int> in, out;
      for (Eigen::Index i = 0; i < N; ++i) (group[static_cast<size_t>(i)] == g ? out : in).push_back(static_cast<int>(i));
      if (in.size() < 2 || out.empty()) continue;
      const Eigen::MatrixXd Xi = rows_of(X, in), Xo = rows_of(X, out);
      Eigen::VectorXd yi(static_cast<Eigen::Index>(in.size())), yo(static_cast<Eigen::Index>(out.size()));
      for (size_t k = 0; k < in.size(); ++k) yi(static_cast<Eigen::Index>(k)) = Y(in[k], a) - mean(a);
      for (size_t k = 0; k < out.size(); ++k) yo(static_cast<Eigen::Index>(k)) = Y(out[k], a) - mean(a);
      Eigen::MatrixXd K = gp::se_ard_gram(Xi, Xi, ell, h.log_sf(a));
      K.diagonal().array() += sn2;
      const Eigen::LLT<Eigen::MatrixXd> llt(K);
      if (llt.info() != Eigen::Success) continue;
      const Eigen::MatrixXd Ks = gp::se_ard_gram(Xo, Xi, ell, h.log_sf(a));
      const Eigen::VectorXd pred = Ks * llt.solve(yi);
      const Eigen::MatrixXd V = llt.matrixL().solve(Ks.transpose());
      double rs = 0.0;
      for (Eigen::Index k = 0; k < yo.size(); ++k) {
        const double r = yo(k) - pred(k), var = std::max(0.0, sf2 - V.col(k).squaredNorm());
        sum += r * r - var;
        rs += r;
        ++count;
      }
      sum_means += rs * rs / double(yo.size());  // n_g · (mean residual)²
    }
    double ms = count > 0 ? sum / double(count) : 0.0;
    // Residuals on one demonstration are correlated in time (a person's offset persists), but a
    // filter treats each step's as independent evidence. Their effective correlation length
    // τ = mean_g(n_g · r̄_g²) / mean(r²) (1 for white residuals, n_g for a constant offset)
    // scales the variance so that τ correlated steps carry one step's worth of evidence.
    if (ms > 0) ms *= std::max(1.0, (sum_means / double(G)) / ms);
    if (ms > sn2) h.log_sn(a) = 0.5 * std::log(ms);
  }
}

Eigen::MatrixXd rows_of(const Eigen::MatrixXd& A, const std::vector<int>& idx) {
  Eigen::MatrixXd B(static_cast<Eigen::Index>(idx.size()), A.cols());
  for (size_t i = 0; i < idx.size(); ++i) B.row(static_cast<Eigen::Index>(i)) = A.row(idx[i]);
  return B;
}

// Rows of X (K×C) linearly interpolated onto P evenly spaced phases.
Eigen::MatrixXd on_phase_grid(const Eigen::MatrixXd& X, int P) {
  const Eigen::Index K = X.rows();
  Eigen::MatrixXd Y(P, X.cols());
  for (int p = 0; p < P; ++p) {
    const double u = double(p) * double(K - 1) / double(P - 1);
    const Eigen::Index i = std::min<Eigen::Index>(static_cast<Eigen::Index>(u), K - 2);
    const double w = u - double(i);
    Y.row(p) = (1.0 - w) * X.row(i) + w * X.row(i + 1);
  }
  return Y;
}

// A demonstration's recorded positions at the K grid phases k / (K − 1), linearly interpolated.
Eigen::MatrixXd on_grid(const io::Demonstration& d, int K) {
  const Eigen::Index T = d.samples();
  Eigen::MatrixXd Y(K, d.position.cols());
  Eigen::Index i = 0;
  for (int k = 0; k < K; ++k) {
    const double t = d.time(0) + d.duration() * double(k) / double(K - 1);
    while (i + 2 < T && d.time(i + 1) <= t) ++i;
    const double w = T < 2 ? 0.0 : std::clamp((t - d.time(i)) / std::max(1e-300, d.time(i + 1) - d.time(i)), 0.0, 1.0);
    Y.row(k) = T < 2 ? d.position.row(0) : ((1.0 - w) * d.position.row(i) + w * d.position.row(i + 1)).eval();
  }
  return Y;
}

// Style scores (TrainOptions::style): R×L, unit variance over the demonstrations.
Eigen::MatrixXd style_scores(const GridSequences& s, int L, int P, double& kept) {
  const auto R = static_cast<Eigen::Index>(s.state.size());
  // The human's trajectory only: the filter can learn a style coordinate only from what the
  // human shows (a component of the robot's motion the human does not reveal would stay at its
  // prior and only add uncertainty). Robot + human scores were tried and were less robust.
  const Eigen::Index C = s.obs[0].cols();
  Eigen::MatrixXd A(R, P * C);
  for (Eigen::Index r = 0; r < R; ++r) {
    const Eigen::MatrixXd g = on_phase_grid(s.obs[static_cast<size_t>(r)], P);
    for (Eigen::Index c = 0; c < C; ++c) A.block(r, c * P, 1, P) = g.col(c).transpose();
  }
  A.rowwise() -= A.colwise().mean();
  for (Eigen::Index c = 0; c < C; ++c) {  // each channel to unit variance over phases and demos
    const double v = A.middleCols(c * P, P).squaredNorm() / double(R * P);
    A.middleCols(c * P, P) /= std::sqrt(std::max(v, 1e-24));
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinU);
  const Eigen::VectorXd sv = svd.singularValues();
  require(sv.size() >= L && sv(L - 1) > 1e-9 * std::max(1e-300, sv(0)),
          "training: --style " + std::to_string(L) + " needs at least " + std::to_string(L + 1) +
              " demonstrations that differ in " + std::to_string(L) + " independent ways");
  kept = sv.head(L).squaredNorm() / std::max(1e-300, sv.squaredNorm());
  return svd.matrixU().leftCols(L) * std::sqrt(double(R - 1));
}

// m_0, P_0 from the demonstrations' first states (rows of `first`): their mean and covariance
// + ε I; the rate's variance widened to the configured speed range (TrainOptions::rate_range_*)
// and its correlations dropped.
void initial_belief(const Eigen::MatrixXd& first, const TrainOptions& options, const StateLayout& layout,
                    Eigen::VectorXd& m0, Eigen::MatrixXd& P0) {
  const int i_rate = layout.rate_index();
  m0 = first.colwise().mean().transpose();
  const Eigen::MatrixXd c = first.rowwise() - m0.transpose();
  P0 = c.transpose() * c / std::max<double>(1.0, double(first.rows() - 1));
  P0 = 0.5 * (P0 + P0.transpose()).eval();
  const double floor = std::max(1e-10, options.initial_cov_floor * std::max(1e-12, P0.diagonal().mean()));
  P0.diagonal().array() += floor;
  if (i_rate >= 0 && options.rate_range_hi > options.rate_range_lo) {
    const double sd = (options.rate_range_hi - options.rate_range_lo) * m0(i_rate) / 4.0;
    const double v = std::max(P0(i_rate, i_rate), sd * sd);
    P0.row(i_rate).setZero();
    P0.col(i_rate).setZero();
    P0(i_rate, i_rate) = v;
  }
}

struct Calibration {
  double kappa = 1.0, nis_before = 0.0, nis_after = 0.0;
};

// Mean normalised innovation squared (and the joints' 95 % coverage) of `model` on the
// demonstrations `which`, every step observed from step 1 on, from N(m0, P0).
double mean_nis(const filter::GpAdfModel& model, const std::vector<Eigen::MatrixXd>& obs,
                const std::vector<Eigen::MatrixXd>& truth, const std::vector<int>& which,
                const Eigen::VectorXd& m0, const Eigen::MatrixXd& P0, double& coverage, long& count) {
  filter::Tracker tracker(model);  // the daemon's own belief holder
  const Eigen::Index F = model.obs_dim();
  const Eigen::MatrixXd Z = Eigen::MatrixXd::Zero(F, F);
  double sum = 0.0, inside = 0.0;
  long n = 0, nq = 0;
  const Eigen::VectorXd& m = tracker.mean();
  const Eigen::MatrixXd& P = tracker.cov();
  for (int r : which) {
    const Eigen::MatrixXd& x = truth[static_cast<size_t>(r)];
    const Eigen::MatrixXd& y = obs[static_cast<size_t>(r)];
    const Eigen::Index Dq = x.cols();
    tracker.reset(m0, P0);
    for (Eigen::Index k = 1; k < y.rows(); ++k) {
      const Eigen::VectorXd pi = y.row(k).transpose();
      const filter::StepResult res = tracker.update(pi, Z);
      if (!res.ok()) continue;
      sum += tracker.workspace().wr.squaredNorm();
      ++n;
      for (Eigen::Index q = 0; q < Dq; ++q, ++nq)
        inside += std::abs(x(k, q) - m(q)) <= 1.959964 * std::sqrt(std::max(0.0, P(q, q)));
    }
  }
  coverage = nq > 0 ? inside / double(nq) : 0.0;
  count = n;
  return n > 0 ? sum / double(n) : 0.0;
}

// κ for h's noise variance (TrainOptions::calibration_folds): per fold, a filter of the same
// hyper-parameters on the other folds' training points and initial states runs on the fold's
// demonstrations; κ by secant steps on log NIS(log κ) until the pooled mean NIS is F (κ ≥ 1).
Calibration calibrate_inflation(const filter::GpAdfModel& full, const std::vector<filter::Targets>& targets,
                                const std::vector<int>& gf, const std::vector<int>& gh, const GridSequences& seq,
                                const Eigen::MatrixXd& first, const TrainOptions& options, const StateLayout& layout) {
  const int R = static_cast<int>(seq.state.size()), K = options.calibration_folds;
  // Recorded samples in, recorded robot to cover, when known; else the smoothed grid sequences.
  const bool raw = seq.raw_obs.size() == seq.state.size() && seq.raw_joints.size() == seq.state.size();
  std::vector<Eigen::MatrixXd> truth;
  for (size_t r = 0; r < seq.state.size(); ++r)
    truth.push_back(raw ? seq.raw_joints[r] : Eigen::MatrixXd(seq.state[r].leftCols(layout.joint_dims())));
  const std::vector<Eigen::MatrixXd>& obs = raw ? seq.raw_obs : seq.obs;
  const gp::GpModel& f = full.f();
  const gp::GpModel& h = full.h();
  struct Fold {
    std::shared_ptr<const gp::GpModel> f;
    Eigen::MatrixXd Xh, Yh;
    std::vector<int> held;
    Eigen::VectorXd m0;
    Eigen::MatrixXd P0;
  };
  std::vector<Fold> folds;
  for (int k = 0; k < K; ++k) {
    Fold fo;
    std::vector<int> in_f, in_h, in_r;
    for (int r = 0; r < R; ++r) (r % K == k ? fo.held : in_r).push_back(r);
    for (size_t i = 0; i < gf.size(); ++i) if (gf[i] % K != k) in_f.push_back(static_cast<int>(i));
    for (size_t i = 0; i < gh.size(); ++i) if (gh[i] % K != k) in_h.push_back(static_cast<int>(i));
    if (fo.held.empty() || in_f.size() < 2 || in_h.size() < 2 || in_r.size() < 2) continue;
    fo.f = std::make_shared<const gp::GpModel>(rows_of(f.inputs(), in_f), rows_of(f.targets(), in_f), f.hyper(), f.mean());
    fo.Xh = rows_of(h.inputs(), in_h);
    fo.Yh = rows_of(h.targets(), in_h);
    initial_belief(rows_of(first, in_r), options, layout, fo.m0, fo.P0);
    folds.push_back(std::move(fo));
  }
  Calibration c;
  if (folds.empty()) return c;
  const double F = full.obs_dim();
  auto pooled = [&](double kappa, double& cov) {
    double sum = 0.0, csum = 0.0;
    long n = 0;
    for (const Fold& fo : folds) {
      gp::GpHyper hh = h.hyper();
      hh.log_sn.array() += 0.5 * std::log(kappa);
      auto hk = std::make_shared<const gp::GpModel>(fo.Xh, fo.Yh, std::move(hh), h.mean());
      const filter::GpAdfModel m(fo.f, hk, targets, full.advanced_inputs());
      double cv = 0.0;
      long cnt = 0;
      const double nis = mean_nis(m, obs, truth, fo.held, fo.m0, fo.P0, cv, cnt);
      sum += nis * double(cnt);
      csum += cv * double(cnt);
      n += cnt;
    }
    cov = n > 0 ? csum / double(n) : 0.0;
    return n > 0 ? sum / double(n) : F;
  };
  double cov = 0.0;
  double nis = pooled(1.0, cov);
  c.nis_before = nis;
  // Secant steps on log NIS against log κ (the first step κ = NIS / F), κ ≥ 1.
  double lk_prev = 0.0, ln_prev = std::log(nis);
  for (int it = 0; it < options.calibration_iterations && nis > F * (1.0 + 1e-3); ++it) {
    double lk = std::log(c.kappa) + std::log(nis / F);
    if (it > 0) {
      const double slope = (std::log(nis) - ln_prev) / (std::log(c.kappa) - lk_prev);
      if (std::isfinite(slope) && slope < -1e-3)
        lk = std::log(c.kappa) + std::clamp((std::log(F) - std::log(nis)) / slope, -2.0, 2.0);
    }
    lk_prev = std::log(c.kappa);
    ln_prev = std::log(nis);
    c.kappa = std::exp(std::max(0.0, lk));
    nis = pooled(c.kappa, cov);
  }
  c.nis_after = nis;
  return c;
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace

int auto_style_dims(int demonstrations) { return std::clamp(demonstrations / 5, 1, 8); }

std::string TrainOptions::validate() const {
  if (!(budget_us > 0 && std::isfinite(budget_us))) return "--budget-us must be > 0";
  if (min_points < 2 || max_points < min_points) return "max_points must be >= min_points >= 2";
  if (stride < 1) return "--stride must be >= 1";
  if (phase_rate && !phase) return "the phase rate needs the phase in the state";
  if (style != kStyleAuto && (style < 0 || style > 16)) return "--style must be 'auto' or in [0, 16]";
  if (style != 0 && !(phase && phase_rate)) return "the style state needs the phase and its rate in the state";
  if (!(std::isfinite(style_ell_floor) && style_ell_floor > 0)) return "style_ell_floor must be > 0";
  if (style_phases < 3) return "style_phases must be >= 3";
  if (!(std::isfinite(rate_range_lo) && std::isfinite(rate_range_hi) && rate_range_lo > 0 && rate_range_hi >= rate_range_lo))
    return "the rate range must be 0 < lo <= hi";
  if (!(std::isfinite(rate_noise) && rate_noise >= 0)) return "rate_noise must be >= 0";
  if (const std::string e = progressive.validate(); !e.empty()) return "progressive." + e;
  if (calibration_folds < 0 || calibration_folds == 1) return "calibration_folds must be 0 or >= 2";
  if (calibration_iterations < 1) return "calibration_iterations must be >= 1";
  if (retrieval_points < 3) return "retrieval_points must be >= 3";
  if (!(initial_cov_floor >= 0)) return "initial_cov_floor must be >= 0";
  if (const std::string g = gpmp.validate(); !g.empty()) return "GPMP: " + g;
  if (gp.restarts < 1 || gp.max_iterations < 1) return "GP training: restarts and iterations must be >= 1";
  return cost.validate();
}

StateLayout TrainOptions::layout(int joints, int demonstrations) const {
  StateLayout l;
  l.joints = joints;
  l.velocities = velocities;
  l.phase = phase;
  l.rate = phase && phase_rate;
  l.style = style == kStyleAuto ? auto_style_dims(demonstrations) : style;
  return l;
}

GridSequences encode_demonstrations(const std::vector<io::Demonstration>& human,
                                    const std::vector<io::Demonstration>& robot, double period,
                                    const TrainOptions& options, const Progress& progress) {
  require(options.validate().empty(), "training options: " + options.validate());
  require(human.size() == robot.size() && human.size() >= 2,
          "training: need at least 2 paired demonstrations (got " + std::to_string(human.size()) +
              " human, " + std::to_string(robot.size()) + " robot)");
  require(std::isfinite(period) && period > 0, "training: the sampling period must be > 0");
  for (size_t r = 0; r < human.size(); ++r) {
    require(human[r].samples() == robot[r].samples() &&
                (human[r].time - robot[r].time).cwiseAbs().maxCoeff() <= 1e-9 * (1 + human[r].duration()),
            "training: " + human[r].source + ": human and robot samples are not time-aligned");
  }
  const double dt = period * options.stride;
  report(progress, 0.0, "GPMP fit (human)");
  const auto hmp = learn::MovementPrimitive::fit(human, options.gpmp);
  report(progress, 0.35, "GPMP fit (robot)");
  const auto rmp = learn::MovementPrimitive::fit(robot, options.gpmp);
  GridSequences s;
  for (int c = 0; c < hmp.n_dof(); ++c) s.human_gpmp.push_back(hmp.dof(c).hyper());
  for (int c = 0; c < rmp.n_dof(); ++c) s.robot_gpmp.push_back(rmp.dof(c).hyper());
  const int J = rmp.n_dof(), F = hmp.n_dof();
  require(options.style != kStyleAuto, "training: resolve --style auto (auto_style_dims) before encoding");
  const StateLayout L = options.layout(J, static_cast<int>(human.size()));
  const int D = L.dim() - L.style;  // the style columns come after the retrieval
  double total = 0;
  for (size_t r = 0; r < human.size(); ++r) {
    report(progress, 0.7 + 0.3 * double(r) / double(human.size()),
           "retrieval " + std::to_string(r + 1) + "/" + std::to_string(human.size()));
    const double dur = robot[r].duration();
    total += dur;
    const int K = static_cast<int>(std::llround(dur / dt)) + 1;
    require(K >= 3, "training: " + robot[r].source + " is shorter than 3 filter steps");
    Eigen::MatrixXd xi(K, D), pi(K, F);
    Eigen::VectorXd pos(K), vel(K);
    for (int c = 0; c < J; ++c) {
      retrieve_dof(rmp.dof(c), robot[r], c, K, options.retrieval_points, pos, vel);
      xi.col(L.joint_index(c)) = pos;
      if (L.velocities) xi.col(L.velocity_index(c)) = vel;
    }
    if (L.phase) xi.col(L.phase_index()) = Eigen::VectorXd::LinSpaced(K, 0.0, 1.0);
    if (L.rate) xi.col(L.rate_index()).setConstant(1.0 / double(K - 1));
    for (int c = 0; c < F; ++c) {
      retrieve_dof(hmp.dof(c), human[r], c, K, options.retrieval_points, pos, vel);
      pi.col(c) = pos;
    }
    s.state.push_back(std::move(xi));
    s.obs.push_back(std::move(pi));
    s.raw_obs.push_back(on_grid(human[r], K));
    s.raw_joints.push_back(on_grid(robot[r], K));
  }
  s.mean_duration = total / double(human.size());
  s.layout = L;
  if (L.style > 0) {
    require(static_cast<int>(human.size()) > L.style,
            "training: --style " + std::to_string(L.style) + " needs more than " +
                std::to_string(L.style) + " demonstrations per task");
    const Eigen::MatrixXd z = style_scores(s, L.style, options.style_phases, s.style_variance_kept);
    for (size_t r = 0; r < s.state.size(); ++r) {
      Eigen::MatrixXd x(s.state[r].rows(), L.dim());
      x << s.state[r], z.row(static_cast<Eigen::Index>(r)).replicate(s.state[r].rows(), 1);
      s.state[r] = std::move(x);
    }
  }
  return s;
}

TaskModel fit_task(const std::string& label, const GridSequences& seq, const TrainOptions& options,
                   const Progress& progress) {
  require(options.validate().empty(), "training options: " + options.validate());
  require(options.style != kStyleAuto, "training: resolve --style auto (auto_style_dims) before fitting");
  require(seq.state.size() == seq.obs.size() && seq.state.size() >= 2, "training: need >= 2 sequences");
  const Eigen::Index D = seq.state[0].cols(), F = seq.obs[0].cols();
  Eigen::Index nf = 0, nh = 0;
  for (size_t r = 0; r < seq.state.size(); ++r) {
    require(seq.state[r].cols() == D && seq.obs[r].cols() == F && seq.state[r].rows() == seq.obs[r].rows() &&
                seq.state[r].rows() >= 2,
            "training: inconsistent grid sequences");
    nf += seq.state[r].rows() - 1;
    nh += seq.state[r].rows();
  }
  // State layout: [joints (and velocities) | phase | phase rate | style]. Per output of f: the
  // joints follow `absolute_targets`; the phase, its rate and the style are integrated (delta).
  const StateLayout& L = seq.layout;
  require(L.validate().empty() && L.dim() == D && L == options.layout(L.joints, static_cast<int>(seq.state.size())),
          "training: the grid sequences do not match the state options");
  const Eigen::Index Dq = L.joint_dims(), i_phase = L.phase_index(), i_rate = L.rate_index();
  const auto [style_begin, style_count] = L.style_range();
  std::vector<filter::Targets> targets(static_cast<size_t>(D), filter::Targets::delta);
  const bool styled = style_count > 0;
  for (Eigen::Index d = 0; d < Dq; ++d)
    if (options.absolute_targets || styled) targets[static_cast<size_t>(d)] = filter::Targets::absolute;
  const bool advance = i_phase >= 0 && i_rate >= 0 && options.exact_phase_advance;  // ρ right after s
  if (advance) targets[static_cast<size_t>(i_phase)] = filter::Targets::advance;
  const bool adv_in = advance && options.joints_at_advanced_phase;
  std::vector<OutputSpec> fspec(static_cast<size_t>(D)), hspec(static_cast<size_t>(F));
  for (Eigen::Index a = 0; a < D; ++a) {
    OutputSpec& o = fspec[static_cast<size_t>(a)];
    o.constant_mean = targets[static_cast<size_t>(a)] == filter::Targets::absolute;
    if (a < Dq && styled) {
      for (Eigen::Index d = 0; d < Dq; ++d) o.ignored_inputs.push_back(static_cast<int>(d));
      if (options.rate_invariant_joints && i_rate >= 0) o.ignored_inputs.push_back(static_cast<int>(i_rate));
    }
    if (a == i_phase && i_rate >= 0)  // Δs = ρ: a function of the rate alone
      for (Eigen::Index d = 0; d < D; ++d)
        if (d != i_rate) o.ignored_inputs.push_back(static_cast<int>(d));
  }
  std::vector<double> style_floor(static_cast<size_t>(D), 0.0);
  for (int d = style_begin; d < style_begin + style_count; ++d)
    style_floor[static_cast<size_t>(d)] = options.style_ell_floor;
  if (styled)
    for (Eigen::Index a = 0; a < Dq; ++a) fspec[static_cast<size_t>(a)].ell_floor = style_floor;
  for (OutputSpec& o : hspec) {
    if (styled) o.ell_floor = style_floor;
    o.constant_mean = options.gp.constant_mean;
    if (styled) {
      for (Eigen::Index d = 0; d < Dq; ++d) o.ignored_inputs.push_back(static_cast<int>(d));
      if (i_rate >= 0) o.ignored_inputs.push_back(static_cast<int>(i_rate));
    }
  }
  Eigen::MatrixXd Xf(nf, D), Yf(nf, D), Xh(nh, D), Yh(nh, F);
  Eigen::MatrixXd first(static_cast<Eigen::Index>(seq.state.size()), D);
  std::vector<int> group_f, group_h;  // demonstration of each pool row
  Eigen::Index i = 0, j = 0;
  for (size_t r = 0; r < seq.state.size(); ++r) {
    const Eigen::MatrixXd& x = seq.state[r];
    const Eigen::Index K = x.rows();
    group_f.insert(group_f.end(), static_cast<size_t>(K - 1), static_cast<int>(r));
    group_h.insert(group_h.end(), static_cast<size_t>(K), static_cast<int>(r));
    first.row(static_cast<Eigen::Index>(r)) = x.row(0);
    Xf.middleRows(i, K - 1) = x.topRows(K - 1);
    Yf.middleRows(i, K - 1) = x.bottomRows(K - 1);
    for (Eigen::Index d = 0; d < D; ++d)
      if (targets[static_cast<size_t>(d)] != filter::Targets::absolute)
        Yf.block(i, d, K - 1, 1) -= x.block(0, d, K - 1, 1);
    if (advance) Yf.block(i, i_phase, K - 1, 1) -= x.block(0, i_rate, K - 1, 1);  // Δs − ρ
    if (adv_in) Xf.block(i, i_phase, K - 1, 1) += x.block(0, i_rate, K - 1, 1);   // inputs B ξ: s + ρ
    i += K - 1;
    Xh.middleRows(j, K) = x;
    Yh.middleRows(j, K) = seq.obs[r];
    j += K;
  }
  // A state dimension that does not move in any demonstration (e.g. a joint held fixed) is made
  // exactly constant: otherwise retrieval round-off gives it a spread of ~1e-12, its
  // length-scale follows that spread and the smallest deviation at run time puts the state
  // out of support.
  for (Eigen::Index d = 0; d < D; ++d) {
    const double mu = Xh.col(d).mean();
    const double sd = std::sqrt((Xh.col(d).array() - mu).square().mean());
    if (sd <= 1e-9 * (1.0 + std::abs(mu))) {
      Xh.col(d).setConstant(mu);
      Xf.col(d).setConstant(mu);
      if (targets[static_cast<size_t>(d)] == filter::Targets::absolute) Yf.col(d).setConstant(mu); else Yf.col(d).setZero();
      for (Eigen::Index r = 0; r < first.rows(); ++r) first(r, d) = mu;
    }
  }
  // Outputs of f with constant targets are static (no moment matching, GpAdfModel): with a
  // style state the rate and style increments always, the phase advance when every
  // demonstration has the same rate.
  int moving = 0;
  for (Eigen::Index d = 0; d < D; ++d) moving += !constant_targets(Yf.col(d));
  const PointBudget pb = points_for_budget(options.cost, options.budget_us, int(D), int(F), int(nf),
                                           int(nh), options.max_points, options.min_points, std::max(1, moving));
  TaskModel t;
  t.label = label;
  t.demonstrations = static_cast<int>(seq.state.size());
  t.mean_duration = seq.mean_duration;
  t.human_gpmp = seq.human_gpmp;
  t.robot_gpmp = seq.robot_gpmp;
  t.estimated_step_us = pb.estimated_step_us;
  t.style_variance_kept = seq.style_variance_kept;

  auto select = [&options](const Eigen::MatrixXd& X, int n, GpTrainingRecord& rec) {
    rec.pool = static_cast<int>(X.rows());
    std::vector<int> idx;
    if (n >= X.rows()) {
      rec.selection = "all";
      for (int k = 0; k < X.rows(); ++k) idx.push_back(k);
    } else if (options.selection == Selection::time_stride) {
      rec.selection = "time-stride";
      for (int k = 0; k < n; ++k)
        idx.push_back(static_cast<int>(std::llround(double(k) * double(X.rows() - 1) / double(std::max(1, n - 1)))));
    } else {
      rec.selection = "farthest-point";
      idx = farthest_point_selection(X, n);
    }
    rec.covering_radius = covering_radius(X, idx);
    return idx;
  };
  report(progress, 0.0, "select points");
  // f: cover the joint input-target space, so that an ambiguous state (a robot at rest that
  // may wait or start) keeps examples of each behaviour instead of one.
  Eigen::MatrixXd XYf(Xf.rows(), 2 * D);
  XYf << Xf, Yf;
  const auto idf = select(XYf, pb.n_f, t.f_record);
  const auto idh = select(Xh, pb.n_h, t.h_record);
  const double share_f = double(D) * pb.n_f * pb.n_f / (double(D) * pb.n_f * pb.n_f + double(F) * pb.n_h * pb.n_h);
  // f's increment outputs have a zero prior mean, so that away from the data they revert to
  // "stay where you are" (math-spec §7); absolute outputs and h keep a constant prior mean.
  gp::GpModel f0 = train_outputs(rows_of(Xf, idf), rows_of(Yf, idf), options, fspec, t.f_record.nlml, progress, 0.0, share_f, "f");
  gp::GpModel h0 = train_outputs(rows_of(Xh, idh), rows_of(Yh, idh), options, hspec, t.h_record.nlml, progress, share_f, 1.0, "h");
  if (styled) {
    // With a style state, f's joint outputs and h are regressions across demonstrations: their
    // noise is what they make on a demonstration they have not seen.
    std::vector<int> gf, gh;
    for (int k : idf) gf.push_back(group_f[static_cast<size_t>(k)]);
    for (int k : idh) gh.push_back(group_h[static_cast<size_t>(k)]);
    std::vector<char> wf(static_cast<size_t>(D), 0), wh(static_cast<size_t>(F), 1);
    for (Eigen::Index a = 0; a < Dq; ++a) wf[static_cast<size_t>(a)] = 1;
    gp::GpHyper hf = f0.hyper(), hh = h0.hyper();
    calibrate_noise(f0.inputs(), f0.targets(), gf, wf, hf, f0.mean());
    calibrate_noise(h0.inputs(), h0.targets(), gh, wh, hh, h0.mean());
    if (options.recording_noise && seq.raw_obs.size() == seq.state.size() && seq.raw_joints.size() == seq.state.size()) {
      // White recording noise on top (TrainOptions::recording_noise): mean square of recorded −
      // smoothed over every grid point of every demonstration.
      const Eigen::Index J = seq.raw_joints[0].cols();
      Eigen::VectorXd vh = Eigen::VectorXd::Zero(F), vq = Eigen::VectorXd::Zero(J);
      double n = 0;
      for (size_t r = 0; r < seq.state.size(); ++r) {
        vh += (seq.raw_obs[r] - seq.obs[r]).colwise().squaredNorm().transpose();
        vq += (seq.raw_joints[r] - seq.state[r].leftCols(J)).colwise().squaredNorm().transpose();
        n += double(seq.obs[r].rows());
      }
      for (Eigen::Index c = 0; c < F; ++c) hh.log_sn(c) = 0.5 * std::log(std::exp(2.0 * hh.log_sn(c)) + vh(c) / n);
      for (Eigen::Index q = 0; q < J && q < Dq; ++q) hf.log_sn(q) = 0.5 * std::log(std::exp(2.0 * hf.log_sn(q)) + vq(q) / n);
    }
    f0 = gp::GpModel(f0.inputs(), f0.targets(), std::move(hf), f0.mean());
    h0 = gp::GpModel(h0.inputs(), h0.targets(), std::move(hh), h0.mean());
  }
  if (i_rate >= 0 && options.rate_noise > 0) {
    // A random walk of the rate: ρ's (static) output of f gets the noise sd rate_noise · ρ̄.
    gp::GpHyper hf = f0.hyper();
    const double rbar = Xf.col(i_rate).mean();
    hf.log_sn(i_rate) = std::max(hf.log_sn(i_rate), std::log(options.rate_noise * rbar));
    f0 = gp::GpModel(f0.inputs(), f0.targets(), std::move(hf), f0.mean());
  }
  auto f = std::make_shared<const gp::GpModel>(std::move(f0));
  auto h = std::make_shared<const gp::GpModel>(std::move(h0));
  t.filter = std::make_shared<const filter::GpAdfModel>(f, h, targets, adv_in);
  initial_belief(first, options, L, t.initial_mean, t.initial_cov);
  if (styled && options.calibration_folds >= 2 && static_cast<int>(seq.state.size()) >= options.calibration_folds) {
    std::vector<int> gf, gh;
    for (int k : idf) gf.push_back(group_f[static_cast<size_t>(k)]);
    for (int k : idh) gh.push_back(group_h[static_cast<size_t>(k)]);
    const Calibration c = calibrate_inflation(*t.filter, targets, gf, gh, seq, first, options, L);
    t.noise_inflation = c.kappa;
    t.calibration_nis_before = c.nis_before;
    t.calibration_nis_after = c.nis_after;
    if (c.kappa != 1.0) {
      gp::GpHyper hh = h->hyper();
      hh.log_sn.array() += 0.5 * std::log(c.kappa);
      h = std::make_shared<const gp::GpModel>(h->inputs(), h->targets(), std::move(hh), h->mean());
      t.filter = std::make_shared<const filter::GpAdfModel>(f, h, targets, adv_in);
    }
  }
  if (options.progressive.on()) {
    auto fm = std::make_shared<filter::GpAdfModel>(*t.filter);
    fm->set_progressive(options.progressive);
    t.filter = std::move(fm);
  }
  report(progress, 1.0, "done");
  return t;
}

TaskModel train_task(const std::string& label, const std::vector<io::Demonstration>& human,
                     const std::vector<io::Demonstration>& robot, double period,
                     const TrainOptions& options, const Progress& progress) {
  auto sub = [&](double a, double b) -> Progress {
    if (!progress) return {};
    return [=](double f, const std::string& s) { progress(a + (b - a) * f, s); };
  };
  TrainOptions o = options;
  if (o.style == kStyleAuto) o.style = auto_style_dims(static_cast<int>(human.size()));
  const GridSequences seq = encode_demonstrations(human, robot, period, o, sub(0.0, 0.4));
  return fit_task(label, seq, o, sub(0.4, 1.0));
}

Bundle train_bundle(const io::Manifest& m, const TrainOptions& options, const std::string& command,
                    const Progress& progress) {
  require(options.validate().empty(), "training options: " + options.validate());
  TrainOptions o = options;
  if (o.style == kStyleAuto) {  // one state layout for every task: from the smallest task
    int fewest = 1 << 30;
    for (size_t t = 0; t < m.tasks.size(); ++t) fewest = std::min(fewest, static_cast<int>(m.tasks[t].files.size()));
    o.style = auto_style_dims(fewest);
  }
  Bundle b;
  b.human_dofs = m.human_names;
  b.robot_dofs = m.robot_names;
  b.human_unit = m.human_unit;
  b.robot_unit = m.robot_unit;
  b.layout = o.layout(static_cast<int>(m.robot_names.size()), 0);  // the style is resolved above
  b.period = m.sampling_period * options.stride;
  const size_t T = m.tasks.size();
  for (size_t t = 0; t < T; ++t) {
    const io::PairedDemonstrations p = io::load_task(m, static_cast<int>(t));
    const std::string label = m.tasks[t].label;
    Progress sub;
    if (progress)
      sub = [&, t](double f, const std::string& s) {
        progress((double(t) + f) / double(T), "task '" + label + "': " + s);
      };
    b.tasks.push_back(train_task(label, p.human, p.robot, m.sampling_period, o, sub));
    for (const auto& f : m.tasks[t].files) b.provenance.inputs.push_back(describe_input(f));
  }
  b.provenance.inputs.insert(b.provenance.inputs.begin(), describe_input(m.path));
  b.provenance.tool = std::string("tandem ") + TANDEM_VERSION;
  b.provenance.command = command;
  b.provenance.created_utc = utc_now();
  TrainingSettings& s = b.training;
  s.budget_us = options.budget_us;
  s.max_points = options.max_points;
  s.stride = options.stride;
  s.ns_per_flop = options.cost.ns_per_flop;
  s.ns_per_exp = options.cost.ns_per_exp;
  s.overhead_us = options.cost.overhead_us;
  s.gpmp_grid = options.gpmp.grid;
  s.gpmp_restarts = options.gpmp.restarts;
  s.gp_restarts = options.gp.restarts;
  b.check();
  return b;
}

}  // namespace tandem::model
