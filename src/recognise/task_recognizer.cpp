#include "tandem/recognise/task_recognizer.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <string>

#include "tandem/core/error.hpp"
#include "tandem/recognise/option_search.hpp"

namespace tandem::recognise {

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
  check_set(classifiers_, train_task_, "");
}

// One classifier per task over the window's dimension, all on the same training inputs, the
// labels +1 exactly for the rows of its task (`train_task`).
void TaskRecognizer::check_set(const std::vector<LaplaceGpc>& set, const Eigen::VectorXi& train_task,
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
    require(g.dim() == window_.dim(), who + " has input dimension " + std::to_string(g.dim()) +
                                          ", the window gives " + std::to_string(window_.dim()));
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
  check_set(classifiers, train_task, "partial windows: ");
  copy.partial_ = std::move(classifiers);
  copy.partial_task_ = std::move(train_task);
  return copy;
}

int TaskRecognizer::max_training_rows() const {
  int n = classifiers_.front().n();
  return partial_.empty() ? n : std::max(n, partial_.front().n());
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
  for (int c = 0; c < tasks(); ++c) eta(c) = classifier(c).probability(features, ws, approx_);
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

std::vector<double> training_fills(const RecognizerOptions& options) {
  std::vector<double> fills = options.prefix_fills;
  const int M = options.features.points;
  if (options.point_fills)
    for (int j = 1; j + 1 < M; ++j) fills.push_back(double(j) / double(M - 1));
  std::sort(fills.begin(), fills.end());
  fills.erase(std::unique(fills.begin(), fills.end()), fills.end());
  return fills;
}

TaskRecognizer train_task_recognizer(const std::vector<TaskData>& tasks,
                                     const RecognizerOptions& options,
                                     RecognizerTrainReport* report) {
  if (options.search) {
    OptionSearchReport search;
    RecognizerOptions chosen = search_recognizer_options(tasks, options, default_search_grid(), &search);
    chosen.search = false;
    RecognizerTrainReport rep;
    TaskRecognizer r = train_task_recognizer(tasks, chosen, &rep).with_selection(search.summary());
    rep.selection = r.selection();
    if (report) *report = rep;
    return r;
  }
  require(tasks.size() >= 2, "task recognizer training: one-vs-rest needs at least 2 tasks, got " +
                                 std::to_string(tasks.size()));
  std::string why = options.decision.validate();
  require(why.empty(), "task recognizer training: " + why);
  std::vector<std::string> names;
  std::vector<io::Demonstration> all;
  std::vector<int> task_of;
  for (size_t c = 0; c < tasks.size(); ++c) {
    require(!tasks[c].demos.empty(),
            "task recognizer training: task '" + tasks[c].name + "' has no demonstrations");
    names.push_back(tasks[c].name);
    for (const auto& d : tasks[c].demos) {
      all.push_back(d);
      task_of.push_back(static_cast<int>(c));
    }
  }
  for (double p : options.prefix_fills)
    require(p > 0.0 && p < 1.0, "task recognizer training: prefix fills must be in (0, 1)");
  const FeatureWindow window = calibrate_window(all, options.features);
  std::vector<Eigen::VectorXd> rows;
  std::vector<int> row_task;
  RecognizerTrainReport rep;
  for (size_t i = 0; i < all.size(); ++i) {
    double progress = 0.0;
    rows.push_back(stream_features(window, all[i].position, &progress));
    row_task.push_back(task_of[i]);
    if (progress < 1.0) ++rep.incomplete_windows;
  }
  // Each stream's beginning at each of `fills`: its features at the first sample whose window
  // fill reaches it (none for a stream whose window is complete or ends before).
  auto add_fill_rows = [&](const std::vector<double>& fills, std::vector<Eigen::VectorXd>& out, std::vector<int>& out_task) {
    for (double p : fills)
      for (size_t i = 0; i < all.size(); ++i) {
        FeatureTracker ft(window);
        for (Eigen::Index k = 0; k < all[i].position.rows() && !ft.complete(); ++k) {
          ft.add(window, all[i].position.row(k).transpose());
          if (ft.progress(window) >= p) {
            out.push_back(ft.features());
            out_task.push_back(task_of[i]);
            break;
          }
        }
      }
  };
  auto stack = [&](const std::vector<Eigen::VectorXd>& r, const std::vector<int>& t, Eigen::MatrixXd& Xs, Eigen::VectorXi& ts) {
    Xs.resize(static_cast<Eigen::Index>(r.size()), window.dim());
    ts.resize(Xs.rows());
    for (Eigen::Index i = 0; i < Xs.rows(); ++i) {
      Xs.row(i) = r[static_cast<size_t>(i)].transpose();
      ts(i) = t[static_cast<size_t>(i)];
    }
  };
  add_fill_rows(training_fills(options), rows, row_task);
  Eigen::MatrixXd X;
  Eigen::VectorXi train_task;
  stack(rows, row_task, X, train_task);
  Eigen::VectorXi groups;
  if (options.tie_length_scales) {
    groups.resize(window.dim());
    for (int d = 0; d < window.dim(); ++d) groups(d) = d % window.channels;
  }
  // One classifier per task (one-vs-rest) on the rows X of tasks `task`.
  auto train_set = [&](const Eigen::MatrixXd& Xs, const Eigen::VectorXi& task, bool record) {
    std::vector<LaplaceGpc> set;
    for (size_t c = 0; c < tasks.size(); ++c) {
      Eigen::VectorXd labels(Xs.rows());
      for (Eigen::Index i = 0; i < Xs.rows(); ++i) labels(i) = task(i) == static_cast<int>(c) ? 1.0 : -1.0;
      GpcTrainReport gr;
      set.push_back(train_gpc(Xs, labels, groups, options.gpc, &gr));
      if (record) {
        rep.log_evidence.push_back(gr.log_evidence);
        rep.iterations.push_back(gr.iterations);
      }
    }
    return set;
  };
  std::vector<LaplaceGpc> classifiers = train_set(X, train_task, true);
  std::vector<LaplaceGpc> partial;
  Eigen::VectorXi partial_task;
  if (options.partial_classifiers) {  // each stream's beginning at the point fills (and prefix fills)
    RecognizerOptions po = options;
    po.point_fills = true;
    std::vector<Eigen::VectorXd> prow;
    std::vector<int> ptask;
    add_fill_rows(training_fills(po), prow, ptask);
    Eigen::MatrixXd Xp;
    stack(prow, ptask, Xp, partial_task);
    partial = train_set(Xp, partial_task, false);
  }
  if (report) *report = rep;
  return TaskRecognizer(std::move(names), window, std::move(classifiers), std::move(train_task), options.decision,
                        options.approx)
      .with_partial_classifiers(std::move(partial), std::move(partial_task));
}

RecognizerWorkspace::RecognizerWorkspace(const TaskRecognizer& model)
    : tracker(model.window()),
      gpc(model.max_training_rows()),
      probability(Eigen::VectorXd::Constant(model.tasks(), 0.5)),
      distribution(Eigen::VectorXd::Constant(model.tasks(), 1.0 / model.tasks())) {}

bool RecognizerWorkspace::fits(const TaskRecognizer& model) const {
  return tracker.fits(model.window()) && gpc.kstar.size() == model.max_training_rows() &&
         probability.size() == model.tasks();
}

void RecognizerWorkspace::reset() {
  tracker.reset();
  probability.setConstant(0.5);
  distribution.setConstant(1.0 / static_cast<double>(distribution.size()));
  decision = kUnknownTask;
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
  ws.tracker.add(model.window(), y);
  ++ws.updates;
  r.progress = ws.tracker.progress(model.window());
  if (!was_complete) {
    const std::vector<LaplaceGpc>& set = model.classifiers_at(r.progress);
    for (int c = 0; c < model.tasks(); ++c)
      ws.probability(c) = set[static_cast<size_t>(c)].probability(ws.tracker.features(), ws.gpc, model.approx());
    ws.distribution = ws.probability / ws.probability.sum();
  }
  const int before = ws.decision;
  const int d = decide(model.rule(), ws.probability, r.progress, before);
  ws.decision = d;
  r.decision = d;
  r.changed = d != before;
  return r;
}

RecognizerWorkspace recognise_stream(const TaskRecognizer& model, const Eigen::MatrixXd& positions,
                                     Eigen::MatrixXd* per_step, Eigen::VectorXi* decisions) {
  const int F = model.window().channels;
  require(positions.cols() == F, "observation stream has " + std::to_string(positions.cols()) +
                                     " channels, the recognizer expects " + std::to_string(F));
  require(positions.rows() >= 2, "observation window too short: need at least 2 samples, got " +
                                     std::to_string(positions.rows()));
  for (Eigen::Index k = 0; k < positions.rows(); ++k)
    require(positions.row(k).allFinite(),
            "observation stream: sample " + std::to_string(k) + " contains NaN or Inf");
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
