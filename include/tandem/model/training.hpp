#pragma once
/// @file
/// From paired human/robot demonstrations to a TaskModel and a Bundle (math-spec §4, §7;
/// docs/model.md "Training").
///
/// Per task:
///  1. GPMP encoding (tandem/learn/gpmp.hpp) of each agent over all its demonstrations:
///     hyper-parameters per DoF.
///  2. Retrieval of every demonstration, conditioned on that demonstration alone with those
///     hyper-parameters, onto the common time grid t_k = k·Δt (Δt = stride × sampling period,
///     K_r = round(duration_r / Δt) + 1 steps), for both agents: smoothed robot positions (and
///     velocities from (D7), per second) give ξ_k, smoothed human positions give π_k.
///  3. Pools: f from all transitions (ξ_{k−1} → Δ = ξ_k − ξ_{k−1}, delta targets (P2)),
///     h from all pairs (ξ_k → π_k).
///  4. Sizes N_f, N_h from the per-step time budget (step_cost.hpp), points chosen by
///     farthest-point traversal over the pool (point_selection.hpp).
///  5. SE-ARD hyper-parameters per output by type-II maximum likelihood on the chosen points
///     (tandem/gp/gp_training.hpp).
///  6. Initial belief: m_0 = mean of the demonstrations' first states, P_0 = their covariance
///     + ε I (math-spec §6 "Initialisation").

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "tandem/gp/gp_training.hpp"
#include "tandem/io/demonstration.hpp"
#include "tandem/io/manifest.hpp"
#include "tandem/learn/gpmp.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/model/state_layout.hpp"
#include "tandem/model/step_cost.hpp"

namespace tandem::model {

/// How the N training points of f and h are chosen from their pools.
enum class Selection {
  farthest_point,  ///< covering of the (input[, target]) space (point_selection.hpp)
  time_stride,     ///< every (pool / N)-th point of the pool in time order (representative)
};

inline constexpr int kStyleAuto = -1;  ///< TrainOptions::style: chosen from the demonstration count

/// The style dimension L for a task of R demonstrations (TrainOptions::style, kStyleAuto rule).
int auto_style_dims(int demonstrations);

/// TrainOptions::rate_noise's default: the rate's sd after one mean motion, relative to ρ̄
/// (docs/evaluation.md "Speed" has the sweep it was chosen from).
inline constexpr double kDefaultRateWalk = 0.2;

/// The per-step sd of the rate's random walk of drift X per mean motion at mean rate ρ̄ (phase per
/// step): X·ρ̄·√ρ̄, whose variance summed over the 1/ρ̄ steps of a motion is (X ρ̄)².
double rate_walk_step_sd(double drift_per_motion, double mean_rate);

/// Two rate modes (filter::RateModes::two) for a model whose f holds the walk `walk_steady` (X
/// per mean motion; TrainOptions::rate_noise) at mean rate ρ̄ (phase per step): a steady mode
/// (f as it is) and a changing one whose walk is `walk_changing` ≥ walk_steady (its extra
/// per-step variance σ(X_c)² − σ(X_s)², rate_walk_step_sd). Per step the person starts a change
/// with probability 1 − exp(−up·ρ̄) and ends one with 1 − exp(−down·ρ̄): `up` and `down` are
/// rates per mean motion, so the chain is the same at any step period.
/// @throws tandem::Error on a bad value.
filter::RateModes two_rate_modes(int rate_index, double mean_rate, double walk_steady, double walk_changing,
                                 double up, double down);

struct TrainOptions {
  /// Append the joint velocities q̇ (from the GPMP retrieval, per second) after the positions:
  /// the "positions+velocities" state.
  bool velocities = false;
  /// Append the normalised phase s = t / duration ∈ [0, 1] of each demonstration to the
  /// state (f learns its advance, h its effect on the observation; the filter estimates it).
  bool phase = true;
  /// Also append the phase rate ρ = Δt / duration (phase advance per filter step, constant over a
  /// demonstration) after the phase: the filter then tracks phase and speed like a
  /// constant-velocity model instead of a random walk with the mean advance. Needs `phase`.
  bool phase_rate = false;
  /// Also append L latent style coordinates z ∈ ℝ^L after the phase rate: per demonstration,
  /// its scores on the first L principal components of the human trajectory on a common phase
  /// grid (each channel standardised), scaled to unit variance over the demonstrations. z is
  /// constant over a demonstration, so f carries it unchanged and the filter accumulates
  /// evidence on it from every observation, like the weight posterior of an interaction ProMP
  /// (docs/model.md "Style state"). The state is then [q (q̇) | s | ρ | z] with the structure:
  /// f's joint outputs absolute (P1) and functions of (s, ρ, z) only; s, ρ, z integrated
  /// (Δs = ρ, Δρ = 0, Δz = 0); h a function of (s, z) only; length-scales along z floored at
  /// `style_ell_floor`; the noise of f's joint outputs and of h raised to their leave-one-
  /// demonstration-out residual. 0: no style (the schema-1 state); kStyleAuto: L = ⌊R / 5⌋
  /// clamped to [1, 8] for the smallest task's R demonstrations. Needs `phase` and `phase_rate`.
  int style = 0;
  /// With a style state: f's joint outputs ignore the phase rate ρ (they are functions of the
  /// phase and the style only, so a faster person is the same motion sooner, not a different one).
  bool rate_invariant_joints = true;
  /// With the phase rate in the state: the phase advances exactly by its rate, s_k = s_{k−1} +
  /// ρ_{k−1} (filter::Targets::advance, exact moments), instead of Δs as a GP of ρ (which
  /// reverts to the demonstrations' mean rate outside their rates).
  bool exact_phase_advance = true;
  /// With the exact phase advance: f reads the advanced state, the phase already moved on by its
  /// rate (filter::GpAdfModel::advanced_inputs), so the joints are trained and predicted as
  /// functions of the phase of their own step, q_k = g(s_k, z), instead of g(s_{k−1}, z), which
  /// answers for s_{k−1} + ρ̄ of the demonstrations and lags (at 2 ×) or leads (at 0.5 ×) a person
  /// of another speed by half a step (docs/model.md "Joints at the advanced phase"). Stored in
  /// the model file (`f_advanced_inputs`, optional).
  bool joints_at_advanced_phase = true;
  /// Speeds the filter must follow, as multiples of the demonstrations' mean rate ρ̄: P_0's ρ
  /// variance is at least ((hi − lo) ρ̄ / 4)² (the range is 4 sd wide around ρ̄), and ρ is
  /// uncorrelated with the rest of P_0 (a speed is not a style). Default {1, 1}: off, the
  /// demonstrations' own spread and correlations — a wide range lets the filter follow 0.5–2×
  /// but costs accuracy at the demonstrations' speeds (docs/evaluation.md "Ablation").
  double rate_range_lo = 1.0, rate_range_hi = 1.0;
  /// The phase rate as a random walk (the phase velocity of Bayesian Interaction Primitives,
  /// Campbell & Ben Amor 2017), so that the filter follows a person who changes speed within a
  /// motion: the sd of ρ after one mean motion duration, relative to ρ̄ (X: ρ's sd grows as
  /// X·ρ̄·√(k ρ̄) over k steps, rate_walk_step_sd per step, the same drift per motion at any step
  /// period). Recorded per task (TaskModel::rate_walk). 0: ρ constant, the demonstrations' model
  /// (docs/model.md "Phase rate as a random walk").
  double rate_noise = kDefaultRateWalk;
  /// Rate modes (filter::RateModes, an IMM over the rate's walk; docs/filter.md "Rate modes"):
  /// with rate_modes_walk = X_c > 0 the filter runs two modes, the steady walk rate_noise and a
  /// changing one of walk X_c ≥ rate_noise, switching into a change rate_modes_up times and out
  /// of one rate_modes_down times per mean motion (two_rate_modes). Stored in the model file
  /// (`rate_modes`, optional). The NIS calibration runs the filter with its modes; the budget is split
  /// over the two modes (each costs one step). 0 (default): one filter.
  double rate_modes_walk = 0.0;
  double rate_modes_up = 1.0, rate_modes_down = 4.0;
  /// The filter's measurement update (filter::ProgressiveUpdate), stored in the model file
  /// (`progressive_update`, optional) so every caller of filter::update follows it. Default: the
  /// plain single update. The NIS calibration (calibration_folds) runs the plain update.
  filter::ProgressiveUpdate progressive;
  /// With a style state: h's noise variance is multiplied by a factor κ ≥ 1 chosen so that the
  /// filter's normalised innovation squared averages F on the training demonstrations, each
  /// filtered (every step observed) by a model of the same hyper-parameters on the other folds'
  /// points (`calibration_folds` folds by demonstration index). 0 folds: κ = 1.
  int calibration_folds = 5;
  int calibration_iterations = 4;  ///< secant iterations on log NIS(log κ), the first κ = NIS / F
  /// With a style state: the recording noise, the mean square of (recorded − smoothed) over the
  /// demonstrations' grid points, is added to h's noise variance per human DoF and to f's
  /// joint-position outputs per joint. f and h are trained on smoothed trajectories, but the
  /// filter is fed recorded samples (each with its own white noise) and its band is meant to
  /// cover the recorded robot.
  bool recording_noise = true;
  int style_phases = 20;          ///< phase grid of the principal component analysis
  double style_ell_floor = 10.0;  ///< floor on the length-scales along z (z has unit variance)
  /// f's joint (and velocity) outputs trained on absolute targets ξ_k (P1) with a constant prior
  /// mean instead of increments (P2); the phase, phase rate and style outputs stay increments.
  /// Implied by a style state.
  bool absolute_targets = false;
  /// Estimated time of one filter step [µs] (step_cost.hpp). The default buys N ≈ 370 per GP on
  /// a letters-sized state (D = 12, F = 2, two moment-matched joints) with the step cost measured
  /// at training, inside the daemon's 4 ms period; a real-time loop that answers each pose within
  /// 1 ms trains with less (scripts/run.sh: --budget-us 1000).
  double budget_us = 2500.0;
  /// Upper bound on N per GP. High enough that the budget, not the cap, sets N on the documented
  /// models (the letters reach N ≈ 370 at the default budget); it bounds the O(N³) training of
  /// a cheap model (few inputs and outputs) whose budget would allow thousands of points.
  int max_points = 500;
  int min_points = 10;        ///< fewer fitting the budget is an error
  Selection selection = Selection::farthest_point;
  int stride = 1;             ///< filter step = stride × sampling period
  int retrieval_points = 100; ///< samples per demonstration the retrieval conditions on
  double initial_cov_floor = 1e-6;  ///< ε of P_0 relative to mean(diag cov), absolute ≥ 1e-10
  learn::GpmpOptions gpmp;    ///< GPMP fit (grid 100 and 2 starts by default, see below)
  gp::GpTrainOptions gp;      ///< SE-ARD training of f and h
  StepCostModel cost;
  /// Fit `cost` to this machine before choosing N (model/cost_calibration.hpp: the task's own
  /// step timed at three sizes, about 0.1–0.5 s per task), so that the budget is a measured one.
  /// Off here, so that a library training is reproducible across machines; `tandem train` turns
  /// it on unless fixed constants are asked for (`--step-cost fixed`, `--ns-per-flop`, …).
  bool measure_cost = false;
  /// One length-scale vector per group of outputs trained alike (f's joints; h's observations),
  /// gp::GpTrainOptions::shared_length_scales: a GP whose moment-matched outputs share it costs
  /// one exponent matrix per step instead of one per output pair, so the budget buys more
  /// points (docs/model.md "Shared length-scales"). Default off: the exact per-output model.
  bool shared_length_scales = false;
  /// Sparse f and h (gp::GpModel::fitc, FITC): the N points the budget allows become inducing
  /// inputs and the posterior is conditioned on the whole pool (every grid point of every
  /// demonstration), so that the step costs what N points cost while using every datum
  /// (docs/model.md "Sparse GP"). The hyper-parameters, the noise calibration and the
  /// inflation κ stay those of the exact model on the chosen points. Training then costs
  /// O(E·N²·pool) more. Default off: the exact model on the chosen points.
  bool sparse = false;
  TrainOptions() {
    gpmp.grid = 100;
    gpmp.restarts = 2;
    gp.restarts = 2;
  }
  std::string validate() const;  ///< empty when valid
  /// The state training builds for `joints` robot joints: [q (q̇) | s | ρ | z] as set above, the
  /// style resolved for `demonstrations` per task when it is kStyleAuto (auto_style_dims).
  StateLayout layout(int joints, int demonstrations) const;
};

/// fraction ∈ [0, 1] of the whole job, and what is being done.
using Progress = std::function<void(double fraction, const std::string& stage)>;

/// Demonstrations of both agents on the model grid: per demonstration a K_r×D state sequence
/// and a K_r×F observation sequence.
struct GridSequences {
  std::vector<Eigen::MatrixXd> state, obs;
  /// The recorded (not smoothed) human and robot positions at the same grid times, linearly
  /// interpolated (K_r×F, K_r×J): what a filter is fed and measured against at run time.
  /// Empty when not known (then the recording noise is not added, TrainOptions::recording_noise).
  std::vector<Eigen::MatrixXd> raw_obs, raw_joints;
  StateLayout layout;  ///< of the state sequences' columns
  double style_variance_kept = 0.0;  ///< share of the standardised variance the style keeps
  std::vector<learn::GpmpHyper> human_gpmp, robot_gpmp;
  double mean_duration = 0.0;
};

/// Steps 1–2. Human and robot demonstrations must pair up (same count, same time stamps).
GridSequences encode_demonstrations(const std::vector<io::Demonstration>& human,
                                    const std::vector<io::Demonstration>& robot, double period,
                                    const TrainOptions& options, const Progress& progress = {});

/// Steps 3–6 from grid sequences.
TaskModel fit_task(const std::string& label, const GridSequences& seq, const TrainOptions& options,
                   const Progress& progress = {});

/// Steps 1–6: one task.
TaskModel train_task(const std::string& label, const std::vector<io::Demonstration>& human,
                     const std::vector<io::Demonstration>& robot, double period,
                     const TrainOptions& options, const Progress& progress = {});

/// Every task of a manifest into one bundle, with provenance (`command` is recorded).
Bundle train_bundle(const io::Manifest& manifest, const TrainOptions& options,
                    const std::string& command, const Progress& progress = {});

}  // namespace tandem::model
