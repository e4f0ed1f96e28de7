#include "tandem/model/cost_calibration.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>

#include "tandem/core/error.hpp"
#include "tandem/filter/tracker.hpp"
#include "tandem/gp/gp_model.hpp"
#include "training_internal.hpp"

namespace tandem::model {

double measure_step_us(const filter::GpAdfModel& model, const Eigen::VectorXd& m0, const Eigen::MatrixXd& P0,
                       const Eigen::VectorXd& pi, int repeats, int rounds) {
  require(repeats >= 1 && rounds >= 1, "measure_step_us: repeats and rounds must be >= 1");
  filter::Tracker tracker(model, 1, filter::InnovationGate::off());  // the daemon's belief holder
  const Eigen::MatrixXd Sp = Eigen::MatrixXd::Zero(pi.size(), pi.size());
  std::vector<double> us(static_cast<size_t>(repeats));
  double best = std::numeric_limits<double>::infinity();
  for (int r = 0; r < rounds; ++r) {
    for (double& u : us) {
      tracker.reset(m0, P0);
      const auto t0 = std::chrono::steady_clock::now();
      tracker.update(pi, Sp);  // predict through f and update through h: one whole step
      u = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    }
    std::nth_element(us.begin(), us.begin() + static_cast<long>(us.size() / 2), us.end());
    best = std::min(best, us[us.size() / 2]);
  }
  return best;
}

namespace {

Eigen::VectorXd column_sd(const Eigen::MatrixXd& X) {
  const Eigen::RowVectorXd mu = X.colwise().mean();
  return ((X.rowwise() - mu).colwise().squaredNorm() / double(X.rows())).cwiseSqrt().transpose();
}

// n rows of X spread evenly over the pool (the first and the last included).
Eigen::MatrixXd spread_rows(const Eigen::MatrixXd& X, int n) {
  Eigen::MatrixXd R(n, X.cols());
  for (int k = 0; k < n; ++k)
    R.row(k) = X.row(static_cast<Eigen::Index>(std::llround(double(k) * double(X.rows() - 1) / double(std::max(1, n - 1)))));
  return R;
}

// A GP on the rows with placeholder scales: the step's cost depends on N, D, E and on which
// outputs are static (constant targets: β = 0 exactly, as in a trained model), not on the values.
// Each output gets its own length-scales (as trained ones have): equal ones would take the
// shared-geometry path of the moment matching, a fraction of the per-output cost.
std::shared_ptr<const gp::GpModel> timing_gp(const Eigen::MatrixXd& X, Eigen::MatrixXd Y, bool shared) {
  Eigen::VectorXd mean = Y.colwise().mean().transpose();
  for (Eigen::Index a = 0; a < Y.cols(); ++a)  // as training makes them: exactly constant, β = 0
    if (detail::constant_targets(Y.col(a))) Y.col(a).setConstant(mean(a));
  const Eigen::VectorXd sx = column_sd(X), sy = column_sd(Y);
  gp::GpHyper h;
  h.log_ell.resize(Y.cols(), X.cols());
  h.log_sf.resize(Y.cols());
  h.log_sn.resize(Y.cols());
  for (Eigen::Index a = 0; a < Y.cols(); ++a) {
    const double spread = shared ? 1.0 : 1.0 + 0.05 * double(a);
    for (Eigen::Index d = 0; d < X.cols(); ++d) h.log_ell(a, d) = std::log(std::max(sx(d), 1e-3) * spread);
    h.log_sf(a) = std::log(std::max(sy(a), 1e-6));
    h.log_sn(a) = h.log_sf(a) - std::log(10.0);
  }
  return std::make_shared<const gp::GpModel>(X, std::move(Y), std::move(h), std::move(mean));
}

void check_shape(const StepShape& s) {
  require(s.Xf.rows() > 0 && s.Xh.rows() > 0 && s.Xf.rows() == s.Yf.rows() && s.Xh.rows() == s.Yh.rows() &&
              s.Xf.cols() == s.Yf.cols() && s.Xh.cols() == s.Xf.cols() && s.Yh.cols() > 0 &&
              s.targets.size() == static_cast<size_t>(s.Xf.cols()),
          "step cost calibration: the pools' dimensions do not chain");
}

}  // namespace

filter::GpAdfModel timing_model(const StepShape& s, int n_f, int n_h) {
  check_shape(s);
  require(n_f >= 1 && n_h >= 1, "step cost calibration: n_f and n_h must be >= 1");
  auto f = timing_gp(spread_rows(s.Xf, n_f), spread_rows(s.Yf, n_f), s.shared_length_scales);
  auto h = timing_gp(spread_rows(s.Xh, n_h), spread_rows(s.Yh, n_h), s.shared_length_scales);
  filter::GpAdfModel m(f, h, s.targets, s.advanced_inputs);
  if (s.progressive.on()) m.set_progressive(s.progressive);
  return m;
}

namespace {

// The slope of measured = o + scale · g by least squares with the intercept o given.
CostCalibration fit_with_overhead(const StepCostModel& base, const std::vector<CostSample>& samples, double o) {
  double sgt = 0, sgg = 0;
  for (const CostSample& x : samples) {
    const double g = x.counted_us - base.overhead_us;
    sgt += g * (x.measured_us - o), sgg += g * g;
  }
  const double scale = sgg > 0 ? sgt / sgg : 0.0;
  require(std::isfinite(scale) && scale > 0.0, "step cost calibration: the timings give no positive scale");
  CostCalibration c;
  c.scale = scale;
  c.cost = base;
  c.cost.ns_per_flop = base.ns_per_flop * scale;
  c.cost.ns_per_exp = base.ns_per_exp * scale;
  c.cost.overhead_us = o;
  c.samples = samples;
  return c;
}

}  // namespace

CostCalibration fit_step_cost(const StepCostModel& base, std::vector<CostSample> samples) {
  require(base.validate().empty(), "step cost model: " + base.validate());
  // measured = o + scale · g, g = counted − base overhead: least squares. The slope given the
  // optimal o is the joint optimum's (its normal equation), so fit_with_overhead finishes it;
  // a negative o (or slope) is refitted through the origin.
  double sg = 0, st = 0, sgg = 0, sgt = 0;
  const double k = double(samples.size());
  for (const CostSample& x : samples) {
    const double g = x.counted_us - base.overhead_us;
    sg += g, st += x.measured_us, sgg += g * g, sgt += g * x.measured_us;
  }
  const double det = k * sgg - sg * sg;
  const double scale = det > 0 ? (k * sgt - sg * st) / det : 0.0;
  const double o = det > 0 ? (st - scale * sg) / k : 0.0;
  return fit_with_overhead(base, samples, o >= 0.0 && scale > 0.0 && std::isfinite(o) ? o : 0.0);
}

CostCalibration calibrate_step_cost(const StepCostModel& base, const StepShape& s, double budget_us, int max_points,
                                    int min_points, int E_f, int repeats) {
  require(base.validate().empty(), "step cost model: " + base.validate());
  check_shape(s);
  require(max_points >= 1 && repeats >= 1, "step cost calibration: max_points and repeats must be >= 1");
  const int D = static_cast<int>(s.Xf.cols()), F = static_cast<int>(s.Yh.cols());
  const int pool_f = static_cast<int>(s.Xf.rows()), pool_h = static_cast<int>(s.Xh.rows());
  const int cap = std::min({max_points, pool_f, pool_h});
  const Eigen::VectorXd m0 = s.Xh.colwise().mean().transpose();
  const Eigen::MatrixXd P0 = (0.01 * column_sd(s.Xh).array().square() + 1e-10).matrix().asDiagonal();
  const Eigen::VectorXd pi = s.Yh.colwise().mean().transpose();
  auto time = [&](int n_f, int n_h) {
    const filter::GpAdfModel m = timing_model(s, n_f, n_h);
    measure_step_us(m, m0, P0, pi, 2);  // warm the caches and the allocator first
    return CostSample{n_f, n_h, measure_step_us(m, m0, P0, pi, repeats, 3),
                      base.step_us(n_f, n_h, D, F, E_f, s.shared_length_scales)};
  };
  // 1. The line through sizes spread over the range N may take, from min_points (where the fixed
  // part of the step dominates, so that the intercept is measured rather than extrapolated) to
  // min(max_points, pools).
  std::vector<CostSample> samples;
  for (int n : {std::min(std::max(2, min_points), cap), cap / 4, cap / 2, cap}) {
    n = std::max(2, n);
    if (samples.empty() || n > samples.back().n_f) samples.push_back(time(n, n));
  }
  CostCalibration c = fit_step_cost(base, samples);
  // The intercept cannot exceed the smallest step timed (a line fitted mostly to large sizes once
  // put it at 518 µs, more than the whole step at N = 50).
  if (c.cost.overhead_us > samples.front().measured_us) c = fit_with_overhead(base, samples, samples.front().measured_us);
  // 2. Anchored where the budget puts N: memory traffic makes the time grow a little faster than
  // the operation counts, so the line is made exact where it is used, not on average over the
  // range. Each round scales the whole model by measured / estimated (clamped to [1/2, 2] against a
  // noisy timing): with time ~ N², a Newton step on N.
  for (int round = 0; round < 3; ++round) {
    const PointBudget pb = points_for_budget(c.cost, budget_us, D, F, pool_f, pool_h, max_points, min_points, E_f,
                                             s.shared_length_scales);
    const CostSample x = time(pb.n_f, pb.n_h);
    c.samples.push_back(x);
    const double r = std::clamp(x.measured_us / pb.estimated_step_us, 0.5, 2.0);
    if (std::abs(r - 1.0) <= 0.05) break;
    c.scale *= r;
    c.cost.ns_per_flop *= r;
    c.cost.ns_per_exp *= r;
    c.cost.overhead_us *= r;
  }
  return c;
}

}  // namespace tandem::model
