// Training of the task recognizer (task_recognizer.hpp): the windows, their training rows
// (whole streams and their beginnings at the fills) and one classifier set per window.
#include <algorithm>
#include <string>

#include "later_window_start.hpp"
#include "tandem/core/error.hpp"
#include "tandem/recognise/option_search.hpp"
#include "tandem/recognise/task_recognizer.hpp"

namespace tandem::recognise {

namespace {

// Stream `d` from where the later window starts (detail::later_start, as observe() finds it):
// the point of the path at `offset` of the first window `window`, unless it is a sample, then
// the samples after it, times from 0. False when the stream never gets there or has fewer than
// 2 samples left.
bool stream_after(const io::Demonstration& d, const FeatureWindow& window, double offset, io::Demonstration& cut) {
  FeatureTracker ft(window);
  for (Eigen::Index k = 0; k < d.position.rows(); ++k) {
    Eigen::VectorXd from = ft.anchor();
    const double before = ft.travelled();
    const Eigen::VectorXd y = d.position.row(k).transpose();
    ft.add(window, y);
    double lambda = 1.0;
    if (!detail::later_start(ft, offset, before, from, y, lambda)) continue;
    const bool point = lambda < 1.0 && k > 0;  // the start is between samples k − 1 and k
    const Eigen::Index rest = d.position.rows() - k, T = rest + (point ? 1 : 0);
    if (T < 2) return false;
    cut.source = d.source;
    cut.dofs = d.dofs;
    cut.time.resize(T);
    cut.position.resize(T, d.n_dof());
    cut.time.tail(rest) = d.time.tail(rest);
    cut.position.bottomRows(rest) = d.position.bottomRows(rest);
    if (point) {
      cut.time(0) = d.time(k) - (1.0 - lambda) * (d.time(k) - d.time(k - 1));
      cut.position.row(0) = from.transpose();
    }
    cut.time.array() -= cut.time(0);
    cut.velocity = Eigen::MatrixXd::Zero(T, d.n_dof());  // not used by the features
    return true;
  }
  return false;
}

}  // namespace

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
  require(options.later_offset >= 0.0 && options.later_offset <= 1.0,
          "task recognizer training: the later window's offset must be in [0, 1] (of the first window's path), got " +
              std::to_string(options.later_offset));
  const FeatureWindow window = calibrate_window(all, options.features);
  RecognizerTrainReport rep;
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
  std::vector<io::Demonstration> later_streams;
  std::vector<int> later_task;
  if (options.later_offset > 0.0)
    for (size_t i = 0; i < all.size(); ++i) {
      io::Demonstration cut;
      if (!stream_after(all[i], window, options.later_offset * window.path_length, cut)) continue;
      later_streams.push_back(std::move(cut));
      later_task.push_back(task_of[i]);
    }
  // The rows of window `w` from `streams`: each whole stream (if `whole`; `incomplete`, if not
  // null, counts those whose window it does not fill) and its beginning at each of `fills` (its
  // features at the first sample whose window fill reaches it; none for a stream whose window is
  // complete or ends before).
  auto rows_of = [&](const FeatureWindow& w, const std::vector<io::Demonstration>& streams, const std::vector<int>& task,
                     bool whole, const std::vector<double>& fills, Eigen::MatrixXd& X, Eigen::VectorXi& row_task,
                     int* incomplete) {
    std::vector<Eigen::VectorXd> rows;
    std::vector<int> rt;
    if (whole)
      for (size_t i = 0; i < streams.size(); ++i) {
        double progress = 0.0;
        rows.push_back(stream_features(w, streams[i].position, &progress));
        rt.push_back(task[i]);
        if (progress < 1.0 && incomplete) ++*incomplete;
      }
    for (double p : fills)
      for (size_t i = 0; i < streams.size(); ++i) {
        FeatureTracker ft(w);
        for (Eigen::Index k = 0; k < streams[i].position.rows() && !ft.complete(); ++k) {
          ft.add(w, streams[i].position.row(k).transpose());
          if (ft.progress(w) >= p) {
            rows.push_back(ft.features());
            rt.push_back(task[i]);
            break;
          }
        }
      }
    X.resize(static_cast<Eigen::Index>(rows.size()), w.dim());
    row_task.resize(X.rows());
    for (Eigen::Index i = 0; i < X.rows(); ++i) {
      X.row(i) = rows[static_cast<size_t>(i)].transpose();
      row_task(i) = rt[static_cast<size_t>(i)];
    }
  };
  Eigen::MatrixXd X;
  Eigen::VectorXi train_task;
  rows_of(window, all, task_of, true, training_fills(options), X, train_task, &rep.incomplete_windows);
  std::vector<LaplaceGpc> classifiers = train_set(X, train_task, true);
  std::vector<LaplaceGpc> partial;
  Eigen::VectorXi partial_task;
  if (options.partial_classifiers) {  // each stream's beginning at the point fills (and prefix fills)
    RecognizerOptions po = options;
    po.point_fills = true;
    Eigen::MatrixXd Xp;
    rows_of(window, all, task_of, false, training_fills(po), Xp, partial_task, nullptr);
    partial = train_set(Xp, partial_task, false);
  }
  LaterWindow later;
  for (size_t c = 0; c < tasks.size() && options.later_offset > 0.0 && rep.no_later_window.empty(); ++c)
    if (std::find(later_task.begin(), later_task.end(), static_cast<int>(c)) == later_task.end())
      rep.no_later_window = "no stream of task '" + tasks[c].name + "' goes on after the later window's start (" +
                            std::to_string(options.later_offset) + " of the first window's path)";
  if (options.later_offset > 0.0 && rep.no_later_window.empty()) {
    later.offset = options.later_offset * window.path_length;
    later.window = calibrate_window(later_streams, options.features);
    Eigen::MatrixXd Xl;
    rows_of(later.window, later_streams, later_task, true, training_fills(options), Xl, later.train_task, nullptr);
    later.classifiers = train_set(Xl, later.train_task, false);
  }
  if (report) *report = rep;
  return TaskRecognizer(std::move(names), window, std::move(classifiers), std::move(train_task), options.decision,
                        options.approx)
      .with_partial_classifiers(std::move(partial), std::move(partial_task))
      .with_later(std::move(later));
}

}  // namespace tandem::recognise
