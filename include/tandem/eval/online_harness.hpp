#pragma once
/// @file
/// The online comparison protocol of issue 8 (letters part): at step k a method commands the
/// robot's point for step k using only the human samples observed up to k, and the commands are
/// scored against the recorded robot trajectory. Method-agnostic: any predictor implementing
/// OnlinePredictor (tandem's filter, the iProMP baseline) runs on the same episodes in the same
/// process.
///
/// Protocol per episode (T samples, times t_0 = 0 < … < t_{T−1}):
///   reset(duration); for k = 0 … T−1: if k % stride == 0 (and the sample is not dropped),
///   observe(t_k, human_k + noise, noise variance); command(t_k) → (mean_k, sd_k).
/// The time of one observe + command pair is measured with a steady clock (reported, never
/// asserted).

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

namespace tandem::eval {

/// One recorded human/robot episode (ground truth), common sample times.
struct Episode {
  std::string source;     ///< file it came from
  Eigen::VectorXd time;   ///< T sample times, time(0) = 0, strictly increasing
  Eigen::MatrixXd human;  ///< T × P
  Eigen::MatrixXd robot;  ///< T × Q (ground truth of the command)
  /// The person's true progress through the recorded motion at each sample, in [0, 1]
  /// (recorded time / recorded duration), set by warp_episode; empty for a recording as it was
  /// (progress = time / duration).
  Eigen::VectorXd phase;
  double phase_duration = 0.0;  ///< the recorded motion's duration, when `phase` is set
  int samples() const { return static_cast<int>(time.size()); }
  double duration() const { return time.size() ? time(time.size() - 1) : 0.0; }
};

/// A method that commands the robot online.
class OnlinePredictor {
 public:
  virtual ~OnlinePredictor() = default;
  virtual std::string name() const = 0;
  /// Start of an episode. `duration` is the episode's true duration; only a method configured
  /// as "phase known" may use it (the harness always passes it; its use must be declared in
  /// the method's name()).
  virtual void reset(double duration) = 0;
  /// Start of episode `e` (what run_online calls): reset(e.duration()) unless a method needs
  /// more of the episode (TruePhasePredictor, the true-phase reference, reads e.phase).
  virtual void reset_episode(const Episode& e) { reset(e.duration()); }
  /// A human sample at time t (dim P) with its own sensor variance per DoF (dim P, ≥ 0; the
  /// noise the protocol added, zeros when none: the filter's Σ_π). Returns false if rejected.
  virtual bool observe(double t, const Eigen::Ref<const Eigen::VectorXd>& human,
                       const Eigen::Ref<const Eigen::VectorXd>& sensor_var) = 0;
  /// The robot command for time t: mean and standard deviation per DoF (dim Q each).
  virtual void command(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd) = 0;
};

/// Which human samples the method sees, and how they are degraded.
struct OnlineProtocol {
  int stride = 1;             ///< observe samples k with k % stride == 0
  /// Each sample due by the stride is dropped with this probability (0 ≤ p < 1), independently,
  /// from a generator seeded with `seed` (the same drops for every method).
  double drop_fraction = 0.0;
  /// Zero-mean Gaussian noise of this standard deviation added to each human DoF of each
  /// observed sample (empty: none; else dim P, ≥ 0); told to the method as sensor_var = sd².
  Eigen::VectorXd noise_sd;
  unsigned long long seed = 1;  ///< one generator per episode, seeded with seed + episode index
  double band_z = 1.959963984540054;  ///< band half-width in σ (95 % two-sided Gaussian)
  std::string validate() const;       ///< empty when valid
};

/// What a method commanded in one episode.
struct EpisodeTrace {
  Eigen::MatrixXd mean, sd;        ///< T × Q
  Eigen::VectorXd step_seconds;    ///< T: wall time of observe (if any) + command at step k
};

/// Scores over all episodes of one run (steps pooled across episodes).
struct OnlineMetrics {
  double rmse = 0.0;            ///< sqrt(mean over steps and DoFs of (mean − truth)²)
  double max_jump = 0.0;        ///< max over episodes and k ≥ 1 of ‖mean_k − mean_{k−1}‖₂
  double truth_max_jump = 0.0;  ///< the same for the ground truth
  /// Mean over steps of ‖Δ³ mean_k‖² / Δt⁶ (third backward difference, mean Δt of the episode),
  /// [unit² / time⁶]; and the same for the ground truth.
  double mean_sq_jerk = 0.0, truth_mean_sq_jerk = 0.0;
  double coverage = 0.0;        ///< share of (step, DoF) with |truth − mean| ≤ band_z · sd
  /// Mean over steps of −log N(truth_k | mean_k, diag sd_k²) (summed over DoFs); sd floored
  /// at 1e-9.
  double nll = 0.0;
  double step_seconds_mean = 0.0, step_seconds_max = 0.0;  ///< per observe + command
  int steps = 0, episodes = 0;
};

/// Runs `method` on every episode under `protocol`; fills `traces` (one per episode) if given.
/// @throws tandem::Error on an invalid protocol, an empty or inconsistent episode, or a command
///         with a non-finite value (NaN must never reach the robot).
OnlineMetrics run_online(OnlinePredictor& method, const std::vector<Episode>& episodes,
                         const OnlineProtocol& protocol, std::vector<EpisodeTrace>* traces = nullptr);

/// The episode replayed at `speed` × its original speed (0.5: half as fast, twice as long):
/// the same sampling period, round((T−1)/speed) + 1 samples, human and robot both linearly
/// interpolated at original time t · speed; `phase` the progress min(t · speed / D, 1).
/// @throws tandem::Error unless speed > 0.
Episode warp_episode(const Episode& e, double speed);

/// A person's speed changing within one motion, as a function of their progress s ∈ [0, 1]
/// through the recorded motion: at progress s they move at speed(s) × the recording's speed
/// (> 0), and at progress `pause_at` (if in [0, 1]) they stop for `pause_fraction` × the
/// recorded duration, then go on.
struct SpeedProfile {
  std::string name;
  std::function<double(double)> speed;
  double pause_at = -1.0;
  double pause_fraction = 0.0;
  /// Constant speed v; the same episode as warp_episode(e, v) up to rounding.
  static SpeedProfile constant(double v);
  /// Speed 1 + a sin 2πs (|a| < 1): faster in the first half, slower in the second for a > 0.
  static SpeedProfile sinusoid(double a);
  /// Speed from `from` at the start to `to` at the end, linear in the progress.
  static SpeedProfile ramp(double from, double to);
  /// Speed 1 with a stop of `fraction` × the duration at progress `at`.
  static SpeedProfile hesitation(double at, double fraction);
};

/// The episode as a person moving with `profile` would perform it: the same sampling period;
/// the new time of progress s is D ∫₀ˢ du / speed(u) (+ the pause after pause_at), sampled until
/// s = 1 (round(new duration / period) + 1 samples); human and robot linearly interpolated at
/// recorded time s·D; `phase` is s at each sample. @throws tandem::Error on a speed that is
/// not positive and finite over [0, 1], a negative pause or a too short result.
Episode warp_episode(const Episode& e, const SpeedProfile& profile);

/// Loads paired episodes from demonstration CSVs (docs/demonstrations.md), one file per episode:
/// human and robot columns of the same file, time from `time_column` or, if empty, k · period.
/// All or nothing: throws tandem::Error naming the file on the first bad one.
std::vector<Episode> load_episodes(const std::vector<std::string>& paths,
                                   const std::vector<std::string>& human_columns,
                                   const std::vector<std::string>& robot_columns,
                                   const std::string& time_column = "", double period = 1.0);

/// The letter pairs' file names dir/pair_NN.csv for NN = first … last (two digits), as the
/// letters data set (../shared/data/thejose5_letters/a_b_pairs) names them.
std::vector<std::string> letter_pair_files(const std::string& dir, int first, int last);

}  // namespace tandem::eval
