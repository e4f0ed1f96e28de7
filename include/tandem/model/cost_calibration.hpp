#pragma once
/// @file
/// The step cost model fitted to the machine that trains: the filter step of the task's own
/// shape, timed at a few training-set sizes, scales StepCostModel's operation counts
/// (docs/model.md, "Step cost").
///
/// Why: the operation counts of step_cost.hpp are a machine-independent shape, but the time per
/// operation is not — the same (7, 3, 100) step takes 305 µs on one machine and 1 030 µs on
/// another — and a fixed pair of constants buys either too few points (a fast machine) or a step
/// that overruns its budget (a slow one). `tandem train` therefore measures by default; fixed
/// constants (`--ns-per-flop`, `--ns-per-exp`, `--step-cost fixed`) keep a training reproducible
/// across machines.

#include <Eigen/Dense>
#include <vector>

#include "tandem/filter/gp_adf.hpp"
#include "tandem/model/step_cost.hpp"

namespace tandem::model {

/// Wall time [µs] of one whole tracker step (filter::Tracker::update: predict through f, update
/// through h, one thread as tandemd runs it, gate off) from the belief N(m0, P0) with the
/// observation `pi` (no extra covariance): the median of `repeats` steps, and with `rounds` > 1
/// the smallest of that many such medians (a burst of other work on the machine during one of
/// them — a lost time slice, a frequency dip — does not count). What `tandem inspect` prints as
/// "measured here" (2 rounds) and what the calibration times (3 rounds).
double measure_step_us(const filter::GpAdfModel& model, const Eigen::VectorXd& m0, const Eigen::MatrixXd& P0,
                       const Eigen::VectorXd& pi, int repeats, int rounds = 1);

/// What a task's filter step will be built from: the pools of f (inputs ξ_{k−1}, targets per
/// output) and of h (inputs ξ_k, observations), the per-output target conventions, f's advanced
/// inputs and the progressive update. The timing models take rows of these pools, so that the
/// static outputs (constant targets), the state dimension and every option are the task's own.
struct StepShape {
  Eigen::MatrixXd Xf, Yf, Xh, Yh;
  std::vector<filter::Targets> targets;
  bool advanced_inputs = false;
  filter::ProgressiveUpdate progressive;
  bool shared_length_scales = false;  ///< TrainOptions::shared_length_scales: one ℓ per GP
};

struct CostCalibration {
  StepCostModel cost;              ///< base constants × scale, overhead fitted
  double scale = 1.0;              ///< measured / counted: the fit's slope
  std::vector<CostSample> samples; ///< every timed size, in the order timed
};

/// The model calibrate_step_cost times for N_f = n_f, N_h = n_h: that many rows of each pool
/// spread evenly over it, placeholder hyper-parameters (the cost does not depend on their
/// values): each input's pool sd as length-scale — a little different per output, so that no
/// shared-geometry shortcut applies, unless shape.shared_length_scales — and each output's sd
/// as signal; static outputs where the pool's targets are constant, as in the trained model.
/// @throws tandem::Error when the shape's dimensions do not chain or a size < 1.
filter::GpAdfModel timing_model(const StepShape& shape, int n_f, int n_h);

/// The least-squares fit of measured = overhead + scale · (counted − base.overhead_us) over
/// `samples`, overhead ≥ 0 (refitted through the origin when the free fit's is negative).
/// @throws tandem::Error when the samples give no positive scale.
CostCalibration fit_step_cost(const StepCostModel& base, std::vector<CostSample> samples);

/// The cost model for `shape` on this machine:
///  1. the step of timing_model(shape, n, n) (measure_step_us, `repeats` steps, 3 rounds, so that
///     a burst of other work on the machine does not cost the model points) at n = min_points and
///     1/4, 1/2 and 1 of min(max_points, pools), fitted as fit_step_cost does (the intercept at
///     most the smallest step timed);
///  2. then anchored where the budget puts N: the step timed at points_for_budget's (N_f, N_h)
///     and the whole model scaled by measured / estimated there (clamped to [1/2, 2]), until the
///     two agree within 5 % (at most 3 rounds; memory traffic makes time grow a little faster
///     than the operation counts, so the fit is made exact where it is used).
/// `E_f`: the outputs of f that are moment-matched, as points_for_budget takes it. About
/// 7 × (3 repeats + 2) steps of up to max_points: 0.1–1.5 s.
/// @throws tandem::Error as timing_model, or as points_for_budget when the budget cannot hold
///         min_points.
CostCalibration calibrate_step_cost(const StepCostModel& base, const StepShape& shape, double budget_us,
                                    int max_points, int min_points, int E_f, int repeats = 15);

}  // namespace tandem::model
