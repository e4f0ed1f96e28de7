#pragma once
/// @file
/// "Unknown" for a motion of no task (docs/recognition.md "Novelty"): beside the classifiers'
/// η, each task's own GP-ADF filter says whether it explains the motion.
///
/// Every observation goes through one filter::Tracker per task (the task's prior, its innovation
/// gate), and the monitor keeps, per task, an exponential moving average over time of the
/// scaled normalised innovation squared r = NIS / nis_scale (TaskModel::nis_scale, measured on
/// the training calibration folds: on demonstrations the filter had not seen, r exceeds
/// χ²_F(0.99) in 1 % of the samples). Task c *explains* the motion while its average is at most
/// `threshold` = χ²_F(1 − `quantile`), i.e. while the recent innovations are on average no
/// larger than the 99th percentile of unseen demonstrations'. The average's weight of a sample
/// is 1 − exp(−Δt/τ) for the time Δt since the previous one (τ = `time_constant_s`), so it
/// means the same at any pose rate; a sample's r is capped at 2·threshold so that one glitch
/// (gated by the tracker) moves the average by at most that much times its weight.
///
/// The decision rule that uses it (runtime::TaskSwitchingLoop, `tandem recognize` and
/// `tandem predict --task auto` on a model file): the classifiers' decision d is taken only
/// when task d explains the motion at that moment and d's filter explains it at least as well as
/// every other task's (by NoveltyOptions::margin_sds of the averages' own noise margin(c),
/// default 0); otherwise the outcome stays unknown, whatever η_d is, until both hold. Once taken
/// it stays (veto()).
///
/// Model / workspace: the bundle is shared read-only; the monitor owns the trackers and sums,
/// sized at construction; observe() allocates nothing and never throws on values.
#include <Eigen/Core>
#include <cmath>
#include <memory>
#include <vector>

#include "tandem/filter/tracker.hpp"
#include "tandem/io/demonstration.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/recognise/task_recognizer.hpp"

namespace tandem::recognise {

/// The standard deviation of an exponential moving average a_k = (1 − w) a_{k−1} + w r_k of a
/// stationary series r of variance `variance` whose autocorrelation at lag ℓ is ρ^ℓ
/// (`rho`, per sample; AR(1)): √(variance · w / (2 − w) · (1 + a) / (1 − a)), a = ρ (1 − w).
/// ρ = 0 and variance 2F: the χ²_F case.
inline double novelty_margin(double variance, double rho, double w) {
  const double a = rho * (1.0 - w);
  return std::sqrt(variance * w / (2.0 - w) * (1.0 + a) / (1.0 - a));
}

struct NoveltyOptions {
  double quantile = 0.01;        ///< threshold = χ²_F(1 − quantile) on the averaged NIS / scale
  double time_constant_s = 0.5;  ///< τ of the moving average [s]
  /// How much better the decided task's filter must explain the motion than every other task's,
  /// in standard deviations of its average (margin(c)): 0, at least as well — the filters' best
  /// must be the classifiers' task (docs/recognition.md "Novelty" says why 0).
  double margin_sds = 0.0;
  /// Empty when valid, else the reason.
  std::string validate() const;
};

class NoveltyMonitor {
 public:
  /// @throws tandem::Error on invalid options or a bundle without tasks.
  explicit NoveltyMonitor(const model::Bundle& bundle, NoveltyOptions options = {});
  /// Forgets the stream (a new person).
  void reset();
  /// The observation y (dim F) at time t_s [s, any origin; increasing] with its extra covariance
  /// Sigma (F×F). The first one of a stream sets the time origin (the filters' prior is at it);
  /// later ones are the filters' step round((t − t₀)/period); one that falls on a step already
  /// observed, or a non-finite one, is skipped. Returns false when skipped.
  /// @throws tandem::Error on wrong sizes only.
  bool observe(double t_s, const Eigen::Ref<const Eigen::VectorXd>& y, const Eigen::Ref<const Eigen::MatrixXd>& Sigma);
  /// True while task c's filter explains the stream (no observation yet: true).
  bool explains(int c) const { return average_(c) <= threshold_; }
  /// True while task c's filter explains the stream and every other task's average exceeds c's
  /// by at least margin_sds · margin(c) (NoveltyOptions::margin_sds; 0: c's is the smallest).
  bool explains_best(int c) const {
    if (!explains(c)) return false;
    for (Eigen::Index j = 0; j < average_.size(); ++j)
      if (j != c && !(average_(c) + opt_.margin_sds * margin_(c) <= average_(j))) return false;
    return true;
  }
  /// The standard deviation of task c's average at the current pose rate (novelty_margin() for
  /// the last sample's weight w): r's variance and autocorrelation as measured on unseen
  /// demonstrations at training (TaskModel::novelty_variance, novelty_autocorrelation; the
  /// autocorrelation per sample ρ^(Δt / period) for poses Δt apart), or, for a model without
  /// them, independent χ²_F samples: √(2F · w / (2 − w)). explains_best() asks for
  /// NoveltyOptions::margin_sds of it. 0 before the first update.
  double margin(int c) const { return margin_(c); }
  /// The moving average of NIS / nis_scale of task c (0 before the first update).
  double average(int c) const { return average_(c); }
  double threshold() const { return threshold_; }
  int tasks() const { return static_cast<int>(trackers_.size()); }
  /// The decision `d` of the classifiers with the novelty test applied, given the outcome
  /// `current` so far: a new decision (d ≠ current) is taken only if task d explains the motion
  /// best (explains_best), else the outcome is kUnknownTask (−1) — the classifiers and the
  /// filters must agree; a decision taken stays (the classifiers alone can withdraw it), so a
  /// person whom the filter follows less well later — a much faster one — is not dropped
  /// mid-motion.
  int veto(int d, int current) const { return d >= 0 && d != current && d < tasks() && !explains_best(d) ? -1 : d; }

 private:
  const model::Bundle& bundle_;
  NoveltyOptions opt_;
  double threshold_ = 0.0;
  std::vector<std::unique_ptr<filter::Tracker>> trackers_;
  Eigen::VectorXd average_, margin_, variance_, rho_;  // rho_: r's autocorrelation at the filter's step
  double t0_ = 0.0, last_t_ = 0.0;
  bool started_ = false, any_ = false;
};

/// Whether the monitor observes the next pose, given the outcome so far and the recognizer's
/// state after that pose: while no task is decided, or the first window still fills. Then it
/// stops (its trackers cost a filter step per task and pose, beside the decided task's own):
/// with the first window complete a decision is no longer the classifiers' early guess, and a
/// later window's switch to another task is judged by the averages of that moment.
inline bool novelty_observes(int outcome, const RecognizerWorkspace& ws) {
  return outcome == kUnknownTask || !ws.tracker.complete();
}

/// A whole stream through a recognizer and a NoveltyMonitor, sample by sample as tandemd does
/// (offline, so the novelty of a sample applies at that sample).
struct NoveltyTrace {
  Eigen::MatrixXd eta;          ///< T×C classifier probabilities
  Eigen::MatrixXd average;      ///< T×C moving averages of NIS / scale
  Eigen::MatrixXd margin;       ///< T×C each task's margin (NoveltyMonitor::margin) after the sample
  Eigen::VectorXi classifier;   ///< T: the classifiers' decision
  Eigen::VectorXi decision;     ///< T: with the novelty test (the outcome)
  double threshold = 0.0;
};

/// Runs `demo` (its time and positions; Σ_π = 0) through `recognizer` and a monitor of
/// `bundle`. @throws tandem::Error as recognise_stream and on a channel count that is not the
/// bundle's observation dimension.
NoveltyTrace novelty_stream(const model::Bundle& bundle, const TaskRecognizer& recognizer, const io::Demonstration& demo,
                            const NoveltyOptions& options = {});

}  // namespace tandem::recognise
