#pragma once
/// @file
/// Estimated cost of one GP-ADF filter step, from the operation counts of math-spec §12, and the
/// training-set sizes that fit a per-step time budget.
///
/// One moment-matching call MM(N, D, E) with per-output length-scales costs about
///   flops = E(E+1)(D+4)·N² + 2E·N²  and  exps = E(E+1)/2 · N²
/// (§12, the N² terms; the O(E·N·D²) and O(D³) terms are added as  E(E+1)·N·D² + E·D³).
/// A step is MM_f(N_f, D, D) + MM_h(N_h, D, F) plus the Kalman part F³/3 + 3DF² + D²F + D³/3.
/// Time = flops · ns_per_flop + exps · ns_per_exp + overhead. The default constants were
/// measured on the project machine (docs/model.md, "Step cost"); `tandem inspect` prints the
/// estimate next to a measured step time for the machine it runs on.

#include <string>
#include <vector>

namespace tandem::model {

struct StepCostModel {
  double ns_per_flop = 0.08;  ///< effective time per floating-point operation [ns]
  double ns_per_exp = 1.2;    ///< time per exponential [ns]
  double overhead_us = 5.0;   ///< fixed cost per step [µs]

  /// Estimated time of one MM(N, D, E) call with mean, covariance and C [µs]. `shared`: the
  /// outputs share their length-scales (one exponent matrix for all pairs: flops
  /// (D + 2E + 2)·N² + 2E·N·D + N·D² + E·D³, exps N²/2 + E·N; the moment matching's shared path).
  double moments_us(int N, int D, int E, bool shared = false) const;
  /// Estimated time of one filter step [µs]; `E_f` outputs of f are moment-matched (the others
  /// are static, filter::GpAdfModel::static_outputs); E_f < 0 means all D. `shared`: f's
  /// moment-matched outputs share one length-scale vector, and h's theirs.
  double step_us(int n_f, int n_h, int D, int F, int E_f = -1, bool shared = false) const;
  std::string validate() const;  ///< empty when valid
};

/// One timed size of a calibration (cost_calibration.hpp).
struct CostSample {
  int n_f = 0, n_h = 0;    ///< points in f and in h
  double measured_us = 0;  ///< the measured step (model::measure_step_us)
  double counted_us = 0;   ///< the uncalibrated model's estimate for the same sizes
};

/// Training-set sizes for f and h.
struct PointBudget {
  int n_f = 0, n_h = 0;
  double estimated_step_us = 0.0;
};

/// Chooses N_f and N_h: each GP gets half of (budget − overhead − Kalman part); each N is the
/// largest whose moment-matching estimate fits its half, capped at `max_points` and at the
/// available pool sizes. Throws tandem::Error when even `min_points` points do not fit.
/// `E_f`: the outputs of f that are moment-matched (< 0: all D); `shared` as in step_us.
PointBudget points_for_budget(const StepCostModel& cost, double budget_us, int D, int F,
                              int pool_f, int pool_h, int max_points, int min_points = 10, int E_f = -1,
                              bool shared = false);

}  // namespace tandem::model
