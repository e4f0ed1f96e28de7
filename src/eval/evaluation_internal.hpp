#pragma once
// Private to tandem_eval: what the parts of `tandem evaluate` share. evaluation.cpp runs the
// parts (run_evaluation) and writes the results; paired_evaluation.cpp is the paired 2-D letters
// (letters, time warp, degraded, UCI), maeda_evaluation.cpp the Maeda hand-overs.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "tandem/eval/evaluation.hpp"
#include "tandem/eval/online_harness.hpp"
#include "tandem/io/demonstration.hpp"
#include "tandem/model/training.hpp"

namespace tandem::eval::detail {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

// Seconds of the steady clock since t0 (evaluation.cpp).
double seconds_since(Clock::time_point t0);

// "every sample", "every 5th", …: the condition's name for a stride (evaluation.cpp).
std::string every_stride(int stride);

// The JSON of one row's metrics (evaluation.cpp).
json metrics_json(const OnlineMetrics& m);

// The result being built (its sections), and the log its rows are printed to.
struct Out {
  json rows = json::array();
  json recognition = json::array();
  json observed_fraction = json::array();  // Maeda: human seen over the first part only
  json figures = json::object();
  json speed_targets = json::array();  // the speed part's targets, one per set, profile and stride
  json timing = json::object();
  std::function<void(const std::string&)> log;
  void say(const std::string& s) const {
    if (log) log(s);
  }
  void row(const std::string& part, const std::string& condition, const std::string& method,
           const OnlineMetrics& m, json extra = json::object()) {
    json r{{"part", part}, {"condition", condition}, {"method", method}, {"metrics", metrics_json(m)}};
    for (auto it = extra.begin(); it != extra.end(); ++it) r[it.key()] = it.value();
    rows.push_back(r);
    char b[256];
    std::snprintf(b, sizeof b, "%-9s %-22s %-34s RMSE %.4f  jump %.4f (truth %.4f)  coverage %.3f  NLL %7.3f  %.0f us",
                  part.c_str(), condition.c_str(), method.c_str(), m.rmse, m.max_jump, m.truth_max_jump,
                  m.coverage, m.nll, 1e6 * m.step_seconds_mean);
    say(b);
  }
};

// The JSON of one episode's figure: truth, human and each method's mean and band (evaluation.cpp).
json trace_json(const Episode& e, const std::vector<std::pair<std::string, EpisodeTrace>>& methods,
                int stride);

// Pools the metrics of several runs (folds, or one model per task): step-weighted means,
// maxima of the maxima.
struct MetricsPool {
  double se = 0, cov = 0, nll = 0, jerk = 0, tjerk = 0, secs = 0;
  OnlineMetrics m;
  void add(const OnlineMetrics& r, int Q) {
    se += r.rmse * r.rmse * r.steps * Q;
    cov += r.coverage * r.steps;
    nll += r.nll * r.steps;
    jerk += r.mean_sq_jerk * r.steps;
    tjerk += r.truth_mean_sq_jerk * r.steps;
    secs += r.step_seconds_mean * r.steps;
    m.max_jump = std::max(m.max_jump, r.max_jump);
    m.truth_max_jump = std::max(m.truth_max_jump, r.truth_max_jump);
    m.step_seconds_max = std::max(m.step_seconds_max, r.step_seconds_max);
    m.steps += r.steps;
    m.episodes += r.episodes;
    q = Q;
  }
  OnlineMetrics result() const {
    OnlineMetrics o = m;
    const double n = std::max(1, m.steps);
    o.rmse = std::sqrt(se / (n * std::max(q, 1)));
    o.coverage = cov / n;
    o.nll = nll / n;
    o.mean_sq_jerk = jerk / n;
    o.truth_mean_sq_jerk = tjerk / n;
    o.step_seconds_mean = secs / n;
    return o;
  }
  int q = 0;
};

// One paired part: its name, training and test episodes, human and robot DoF names.
struct PairedSet {
  std::string part;
  double sample_s = 1.0;  // seconds per sample: the episodes' time unit (the gate's time is in s)
  std::vector<Episode> train, test;
  std::vector<std::string> hnames, rnames;
};

// The rows of one paired part: letters, time warp, degraded conditions and the speed part, or UCI
// letters 'a' (paired_evaluation.cpp).
void run_paired(const PairedSet& set, const EvaluationOptions& o, bool with_warp, bool with_degraded, Out& out,
                bool with_speed = false);

// The speed part's profiles: the constant speeds, then (if asked) the sinusoid, the ramp and
// the stop (speed_evaluation.cpp).
std::vector<SpeedProfile> speed_profiles(const EvaluationOptions& o);

// One model of a speed set (a set may have one per task) and the test episodes it answers:
// tandem's filter, iProMP (phase estimated) and `phase_known` (iProMP with the phase from the
// duration, which the speed part tells the person's true progress).
struct SpeedGroup {
  OnlinePredictor* tandem = nullptr;
  OnlinePredictor* estimated = nullptr;
  OnlinePredictor* phase_known = nullptr;
  std::vector<Episode> test;
};

// The groups of a speed set and the predictors they point to: add() trains tandem's model on
// (H, R) (sampling period `dt`, settings `options`, filter step `period`) and fits iProMP on the
// same demonstrations, for these test episodes (speed_evaluation.cpp).
class SpeedModels {
 public:
  /// The tandem predictors run `o`'s gate settings (EvaluationOptions::gate_false_alarm, _phase_slip).
  explicit SpeedModels(const EvaluationOptions& o);
  ~SpeedModels();
  void add(const std::vector<io::Demonstration>& H, const std::vector<io::Demonstration>& R, double dt,
           const model::TrainOptions& options, double period, std::vector<Episode> test);
  const std::vector<SpeedGroup>& groups() const { return groups_; }

 private:
  std::vector<std::unique_ptr<OnlinePredictor>> owned_;
  std::vector<SpeedGroup> groups_;
  double gate_false_alarm_, gate_phase_slip_;
};

// The speed part on one set (`part`: "letters", "maeda", "handover"): every profile at every
// speed stride, the metrics pooled over the groups; rows in part "speed" and one target row per
// profile and stride (speed_evaluation.cpp).
void run_speed(const std::string& part, const std::vector<SpeedGroup>& groups, const EvaluationOptions& o, Out& out);

// The speed part on the synthetic hand-over (eval::generate_synthetic_handover, seed o.seed):
// per task a model on 16 generated demonstrations, tested on 8 others (speed_evaluation.cpp).
void run_speed_handover(const EvaluationOptions& o, Out& out);

// The Maeda 3-task hand-overs in `dir`: trajectories and task recognition, leave-one-out
// (with o.maeda), and the speed part (with o.speed: per task a model on two thirds of its
// demonstrations, tested on the other third) (maeda_evaluation.cpp).
void run_maeda(const std::string& dir, const EvaluationOptions& o, Out& out);

}  // namespace tandem::eval::detail
