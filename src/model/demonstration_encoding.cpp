// Demonstrations to grid sequences (encode_demonstrations): every demonstration retrieved from
// its GPMP on the filter's time grid, the phase and rate columns, and the style scores.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/SVD>

#include "tandem/core/error.hpp"
#include "tandem/model/training.hpp"
#include "training_internal.hpp"

namespace tandem::model {
using detail::report;

namespace {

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

}  // namespace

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

namespace detail {

Eigen::VectorXd observation_step_limit(const GridSequences& seq) {
  const std::vector<Eigen::MatrixXd>& obs = seq.raw_obs.empty() ? seq.obs : seq.raw_obs;
  if (obs.empty()) return {};
  Eigen::VectorXd L = Eigen::VectorXd::Zero(obs.front().cols()), scale = L;
  for (const Eigen::MatrixXd& Y : obs) {
    scale = scale.cwiseMax(Y.cwiseAbs().colwise().maxCoeff().transpose());
    if (Y.rows() >= 2)
      L = L.cwiseMax((Y.bottomRows(Y.rows() - 1) - Y.topRows(Y.rows() - 1)).cwiseAbs().colwise().maxCoeff().transpose());
  }
  return L.cwiseMax(1e-6 * (scale.array() + 1.0).matrix());
}

}  // namespace detail

}  // namespace tandem::model
