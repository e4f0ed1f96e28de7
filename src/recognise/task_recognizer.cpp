#include "tandem/recognise/task_recognizer.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <string>

#include "later_window_start.hpp"
#include "tandem/core/error.hpp"

namespace tandem::recognise {

namespace {

// η of each task's classifier in `set` for `features` (allocation-free with a sized `gpc`).
void set_probabilities(const std::vector<LaplaceGpc>& set, const Eigen::VectorXd& features, GpcWorkspace& gpc,
                       ProbabilityApprox approx, Eigen::Ref<Eigen::VectorXd> eta) {
  for (size_t c = 0; c < set.size(); ++c)
    eta(static_cast<Eigen::Index>(c)) = set[c].probability(features, gpc, approx);
}

// The later window's size for the workspace: its own, or the first's when there is none.
const FeatureWindow& later_or_first(const TaskRecognizer& model) {
  return model.has_later() ? model.later().window : model.window();
}

}  // namespace

std::string DecisionRule::validate() const {
  if (!(threshold > 0.5 && threshold < 1.0))
    return "decision threshold must be in (0.5, 1) (0.5 is the prior far from the data), got " +
           std::to_string(threshold);
  if (!(release > 0.0 && release <= threshold))
    return "decision release level must be in (0, threshold], got " + std::to_string(release);
  if (!(min_progress >= 0.0 && min_progress <= 1.0))
    return "decision min_progress must be in [0, 1], got " + std::to_string(min_progress);
  return "";
}

TaskRecognizer::TaskRecognizer(std::vector<std::string> names, FeatureWindow window,
                               std::vector<LaplaceGpc> classifiers, Eigen::VectorXi train_task,
                               DecisionRule rule, ProbabilityApprox approx)
    : names_(std::move(names)),
      window_(window),
      classifiers_(std::move(classifiers)),
      train_task_(std::move(train_task)),
      rule_(rule),
      approx_(approx) {
  const int C = static_cast<int>(names_.size());
  require(C >= 1, "task recognizer: the model has no tasks");
  std::set<std::string> seen;
  for (const auto& n : names_) {
    require(!n.empty(), "task recognizer: a task has an empty name");
    require(seen.insert(n).second, "task recognizer: task name '" + n + "' appears twice");
  }
  std::string why = window_.validate();
  require(why.empty(), "task recognizer: " + why);
  why = rule_.validate();
  require(why.empty(), "task recognizer: " + why);
  require(approx_ == ProbabilityApprox::mackay || approx_ == ProbabilityApprox::probit,
          "task recognizer: unknown probability approximation");
  check_set(classifiers_, train_task_, window_.dim(), "");
}

// One classifier per task over the window's dimension, all on the same training inputs, the
// labels +1 exactly for the rows of its task (`train_task`).
void TaskRecognizer::check_set(const std::vector<LaplaceGpc>& set, const Eigen::VectorXi& train_task, int dim,
                               const std::string& which) const {
  const int C = tasks();
  require(static_cast<int>(set.size()) == C,
          "task recognizer: " + which + std::to_string(C) + " tasks but " + std::to_string(set.size()) + " classifiers");
  const Eigen::MatrixXd& X = set.front().inputs();
  const Eigen::Index N = X.rows();
  require(train_task.size() == N, "task recognizer: " + which + std::to_string(N) + " training rows but " +
                                      std::to_string(train_task.size()) + " training task indices");
  require(N == 0 || (train_task.minCoeff() >= 0 && train_task.maxCoeff() < C),
          "task recognizer: " + which + "a training task index is outside 0.." + std::to_string(C - 1));
  for (int c = 0; c < C; ++c) {
    const LaplaceGpc& g = set[static_cast<size_t>(c)];
    const std::string who = "task recognizer: " + which + "classifier of task '" + names_[static_cast<size_t>(c)] + "'";
    require(g.dim() == dim, who + " has input dimension " + std::to_string(g.dim()) + ", the window gives " +
                                std::to_string(dim));
    require(g.n() == N && g.inputs() == X, who + " has other training inputs than task '" +
                                               names_.front() + "'");
    for (Eigen::Index i = 0; i < N; ++i)
      require(g.labels()(i) == (train_task(i) == c ? 1.0 : -1.0),
              who + ": label of training row " + std::to_string(i) +
                  " disagrees with its training task");
  }
}

TaskRecognizer TaskRecognizer::with_partial_classifiers(std::vector<LaplaceGpc> classifiers,
                                                        Eigen::VectorXi train_task) const {
  TaskRecognizer copy = *this;
  if (classifiers.empty()) {
    copy.partial_.clear();
    copy.partial_task_.resize(0);
    return copy;
  }
  check_set(classifiers, train_task, window_.dim(), "partial windows: ");
  copy.partial_ = std::move(classifiers);
  copy.partial_task_ = std::move(train_task);
  return copy;
}

TaskRecognizer TaskRecognizer::with_later(LaterWindow later) const {
  TaskRecognizer copy = *this;
  if (later.classifiers.empty()) {
    copy.later_ = LaterWindow{};
    return copy;
  }
  const std::string why = later.window.validate();
  require(why.empty(), "task recognizer: later window: " + why);
  require(later.window.channels == window_.channels,
          "task recognizer: later window has " + std::to_string(later.window.channels) + " channels, the first " +
              std::to_string(window_.channels));
  require(later.offset > 0.0 && later.offset <= window_.path_length,
          "task recognizer: later window offset must be in (0, " + std::to_string(window_.path_length) +
              "] (the first window's path), got " + std::to_string(later.offset));
  check_set(later.classifiers, later.train_task, later.window.dim(), "later window: ");
  copy.later_ = std::move(later);
  return copy;
}

int TaskRecognizer::max_training_rows() const {
  int n = classifiers_.front().n();
  if (!partial_.empty()) n = std::max(n, partial_.front().n());
  if (has_later()) n = std::max(n, later_.classifiers.front().n());
  return n;
}

int TaskRecognizer::task_index(const std::string& name) const {
  for (size_t c = 0; c < names_.size(); ++c)
    if (names_[c] == name) return static_cast<int>(c);
  return kUnknownTask;
}

Eigen::VectorXd TaskRecognizer::probabilities(const Eigen::VectorXd& features) const {
  require(features.size() == window_.dim(),
          "task recognizer: feature vector has " + std::to_string(features.size()) +
              " entries, expected " + std::to_string(window_.dim()));
  require(features.allFinite(), "task recognizer: feature vector contains NaN or Inf");
  GpcWorkspace ws(classifiers_.front().n());
  Eigen::VectorXd eta(tasks());
  set_probabilities(classifiers_, features, ws, approx_, eta);
  return eta;
}

TaskRecognizer TaskRecognizer::with_rule(const DecisionRule& rule) const {
  TaskRecognizer copy = *this;
  const std::string why = rule.validate();
  require(why.empty(), "task recognizer: " + why);
  copy.rule_ = rule;
  return copy;
}

TaskRecognizer TaskRecognizer::with_selection(std::string selection) const {
  TaskRecognizer copy = *this;
  copy.selection_ = std::move(selection);
  return copy;
}

RecognizerWorkspace::RecognizerWorkspace(const TaskRecognizer& model)
    : tracker(model.window()),
      later_tracker(later_or_first(model)),
      gpc(model.max_training_rows()),
      probability(Eigen::VectorXd::Constant(model.tasks(), 0.5)),
      distribution(Eigen::VectorXd::Constant(model.tasks(), 1.0 / model.tasks())),
      first_probability(probability),
      later_probability(probability),
      later_from(Eigen::VectorXd::Zero(model.window().channels)) {}

bool RecognizerWorkspace::fits(const TaskRecognizer& model) const {
  return tracker.fits(model.window()) && later_tracker.fits(later_or_first(model)) &&
         gpc.kstar.size() == model.max_training_rows() && probability.size() == model.tasks();
}

void RecognizerWorkspace::reset() {
  tracker.reset();
  later_tracker.reset();
  probability.setConstant(0.5);
  first_probability.setConstant(0.5);
  later_probability.setConstant(0.5);
  distribution.setConstant(1.0 / static_cast<double>(distribution.size()));
  first_decision = later_decision = decision = kUnknownTask;
  updates = 0;
}

int decide(const DecisionRule& rule, const Eigen::Ref<const Eigen::VectorXd>& eta, double progress,
           int previous) {
  if (!(progress >= rule.min_progress) || eta.size() == 0) return kUnknownTask;
  Eigen::Index best = 0;
  const double eta_best = eta.maxCoeff(&best);
  const int b = static_cast<int>(best);
  if (previous >= 0 && previous < eta.size() && eta(previous) >= rule.release) {
    if (b != previous && eta_best >= rule.threshold && eta_best > eta(previous)) return b;
    return previous;
  }
  return eta_best >= rule.threshold ? b : kUnknownTask;
}

const char* describe(ObserveCode code) {
  switch (code) {
    case ObserveCode::ok: return "ok";
    case ObserveCode::non_finite_observation:
      return "observation contains NaN or Inf: rejected, recognizer state unchanged";
  }
  return "unknown code";
}

ObserveResult observe(const TaskRecognizer& model, RecognizerWorkspace& ws,
                      const Eigen::Ref<const Eigen::VectorXd>& y) {
  // Checked with `if` (require() would build its message string, an allocation, every call).
  if (!ws.fits(model)) throw Error("task recognizer: the workspace was made for another model");
  if (y.size() != model.window().channels)
    throw Error("task recognizer: observation has " + std::to_string(y.size()) +
                " entries, expected " + std::to_string(model.window().channels));
  ObserveResult r;
  r.decision = ws.decision;
  r.progress = ws.tracker.progress(model.window());
  if (!y.allFinite()) {
    r.code = ObserveCode::non_finite_observation;
    return r;
  }
  const bool was_complete = ws.tracker.complete();
  const bool later_waits = model.has_later() && ws.later_tracker.samples() == 0;
  double path_before = 0.0;
  if (later_waits) {
    ws.later_from = ws.tracker.anchor();
    path_before = ws.tracker.travelled();
  }
  ws.tracker.add(model.window(), y);
  ++ws.updates;
  r.progress = ws.tracker.progress(model.window());
  if (!was_complete)
    set_probabilities(model.classifiers_at(r.progress), ws.tracker.features(), ws.gpc, model.approx(),
                      ws.first_probability);
  ws.first_decision = decide(model.rule(), ws.first_probability, r.progress, ws.first_decision);
  double lambda = 1.0;
  const bool later_starts =
      later_waits && detail::later_start(ws.tracker, model.later().offset, path_before, ws.later_from, y, lambda);
  if (model.has_later() && (!later_waits || later_starts)) {  // the later window's samples, from its start
    const LaterWindow& lw = model.later();
    const bool later_was_complete = ws.later_tracker.complete();
    if (later_starts && lambda < 1.0) ws.later_tracker.add(lw.window, ws.later_from);
    ws.later_tracker.add(lw.window, y);
    const double lp = ws.later_tracker.progress(lw.window);
    if (!later_was_complete)
      set_probabilities(lw.classifiers, ws.later_tracker.features(), ws.gpc, model.approx(), ws.later_probability);
    ws.later_decision = decide(model.rule(), ws.later_probability, lp, ws.later_decision);
  }
  // The later window's decision is the outcome where the first has none, and overrides the
  // first's once its own window is complete (a partly filled one has not seen its stretch of the
  // motion yet); the η is that of the window whose decision is the outcome.
  const bool later_decides = ws.later_decision != kUnknownTask &&
                             (ws.first_decision == kUnknownTask || ws.later_tracker.complete());
  ws.probability = later_decides ? ws.later_probability : ws.first_probability;
  ws.distribution = ws.probability / ws.probability.sum();
  const int before = ws.decision;
  const int d = later_decides ? ws.later_decision : ws.first_decision;
  ws.decision = d;
  r.decision = d;
  r.changed = d != before;
  return r;
}

void check_stream(const TaskRecognizer& model, const Eigen::MatrixXd& positions) {
  const int F = model.window().channels;
  require(positions.cols() == F, "observation stream has " + std::to_string(positions.cols()) +
                                     " channels, the recognizer expects " + std::to_string(F));
  require(positions.rows() >= 2, "observation window too short: need at least 2 samples, got " +
                                     std::to_string(positions.rows()));
  for (Eigen::Index k = 0; k < positions.rows(); ++k)
    require(positions.row(k).allFinite(),
            "observation stream: sample " + std::to_string(k) + " contains NaN or Inf");
}

RecognizerWorkspace recognise_stream(const TaskRecognizer& model, const Eigen::MatrixXd& positions,
                                     Eigen::MatrixXd* per_step, Eigen::VectorXi* decisions) {
  check_stream(model, positions);
  const int F = model.window().channels;
  RecognizerWorkspace ws(model);
  if (per_step) per_step->resize(positions.rows(), model.tasks());
  if (decisions) decisions->resize(positions.rows());
  Eigen::VectorXd y(F);
  for (Eigen::Index k = 0; k < positions.rows(); ++k) {
    y = positions.row(k).transpose();
    const ObserveResult r = observe(model, ws, y);
    if (per_step) per_step->row(k) = ws.probability.transpose();
    if (decisions) (*decisions)(k) = r.decision;
  }
  return ws;
}

}  // namespace tandem::recognise
