#include "tandem/recognise/option_search.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "tandem/core/error.hpp"

namespace tandem::recognise {

std::vector<SearchCandidate> default_search_grid() {
  std::vector<SearchCandidate> grid;
  for (double window : {0.3, 0.45, 0.6})
    for (bool relative : {false, true})
      for (double min_progress : {0.5, 0.8, 1.0}) grid.push_back({window, relative, min_progress});
  return grid;
}

RecognizerOptions candidate_options(const std::vector<io::Demonstration>& demos, const RecognizerOptions& base,
                                    const SearchCandidate& c) {
  RecognizerOptions o = base;
  o.search = false;
  o.features.unit = WindowUnit::fraction;
  o.features.length = c.window;
  o.features.relative_to_start = c.relative;
  o.features.min_step = 0.0;
  o.decision.min_progress = c.min_progress;
  const FeatureWindow w = calibrate_window(demos, o.features);
  o.features.min_step = w.path_length / (4.0 * (w.points - 1));
  return o;
}

namespace {

// One held-out stream's verdict under a recognizer trained without it.
void score_stream(const TaskRecognizer& r, const io::Demonstration& d, int truth, CandidateScore& s) {
  Eigen::VectorXi dec;
  const RecognizerWorkspace end = recognise_stream(r, d.position, nullptr, &dec);
  const Eigen::Index T = dec.size();
  int changes = 0, first = -1;
  bool wrong = false;
  for (Eigen::Index k = 0; k < T; ++k) {
    if (dec(k) != (k == 0 ? kUnknownTask : dec(k - 1))) ++changes;
    if (dec(k) != kUnknownTask && dec(k) != truth) wrong = true;
    if (first < 0 && dec(k) != kUnknownTask) first = static_cast<int>(k);
  }
  ++s.streams;
  s.log_eta += std::log(std::max(end.probability(truth), 1e-300));
  if (wrong) ++s.wrong;
  if (!wrong && changes == 1 && dec(T - 1) == truth) {
    s.decided_at += static_cast<double>(first) / static_cast<double>(T);
    ++s.clean;
  }
}

}  // namespace

RecognizerOptions search_recognizer_options(const std::vector<TaskData>& tasks, const RecognizerOptions& base,
                                            const std::vector<SearchCandidate>& grid, OptionSearchReport* report) {
  require(tasks.size() >= 2, "recognizer settings search: needs at least 2 tasks");
  require(!grid.empty(), "recognizer settings search: empty grid");
  std::vector<io::Demonstration> all;
  std::vector<int> task_of;
  for (size_t c = 0; c < tasks.size(); ++c) {
    require(!tasks[c].demos.empty(), "recognizer settings search: task '" + tasks[c].name + "' has no demonstrations");
    for (const auto& d : tasks[c].demos) {
      all.push_back(d);
      task_of.push_back(static_cast<int>(c));
    }
  }
  const int N = static_cast<int>(all.size());
  const int K = N <= 24 ? N : 10;
  OptionSearchReport rep;
  rep.folds = K;
  rep.streams = N;
  // Candidates that differ only in min_progress share their recognizers (the decision rule is
  // applied online, not trained): each fold's recognizer is trained once per window and frame.
  rep.scores.resize(grid.size());
  std::vector<char> done(grid.size(), 0);
  for (size_t g = 0; g < grid.size(); ++g) {
    if (done[g]) continue;
    std::vector<size_t> group;
    for (size_t i = g; i < grid.size(); ++i)
      if (!done[i] && grid[i].window == grid[g].window && grid[i].relative == grid[g].relative) {
        group.push_back(i);
        done[i] = 1;
      }
    for (size_t i : group) {
      rep.scores[i] = CandidateScore{};
      rep.scores[i].candidate = grid[i];
      rep.scores[i].decided_at = 0.0;
    }
    try {
      const RecognizerOptions o = candidate_options(all, base, grid[g]);
      for (int k = 0; k < K; ++k) {
        std::vector<TaskData> train(tasks.size());
        for (size_t c = 0; c < tasks.size(); ++c) train[c].name = tasks[c].name;
        for (int i = 0; i < N; ++i)
          if (i % K != k) train[static_cast<size_t>(task_of[static_cast<size_t>(i)])].demos.push_back(all[static_cast<size_t>(i)]);
        bool every_task = true;
        for (const auto& t : train) every_task = every_task && !t.demos.empty();
        if (!every_task) continue;  // a task's only demonstration is held out: nothing to learn it from
        const TaskRecognizer r = train_task_recognizer(train, o);
        for (size_t c : group) {
          DecisionRule rule = r.rule();
          rule.min_progress = grid[c].min_progress;
          const TaskRecognizer rc = r.with_rule(rule);
          for (int i = k; i < N; i += K)
            score_stream(rc, all[static_cast<size_t>(i)], task_of[static_cast<size_t>(i)], rep.scores[c]);
        }
      }
      for (size_t c : group) rep.scores[c].trained = rep.scores[c].streams > 0;
    } catch (const Error&) {
      for (size_t c : group) rep.scores[c].trained = false;
    }
    for (size_t c : group) {
      CandidateScore& s = rep.scores[c];
      s.decided_at = s.clean > 0 ? s.decided_at / s.clean : 1.0;
    }
  }
  for (size_t i = 0; i < rep.scores.size(); ++i) {
    const CandidateScore& s = rep.scores[i];
    if (!s.trained) continue;
    if (rep.chosen < 0) {
      rep.chosen = static_cast<int>(i);
      continue;
    }
    const CandidateScore& b = rep.scores[static_cast<size_t>(rep.chosen)];
    if (s.score() > b.score() ||
        (s.score() == b.score() && (s.decided_at < b.decided_at - 1e-9 ||
                                    (s.decided_at < b.decided_at + 1e-9 && s.log_eta > b.log_eta))))
      rep.chosen = static_cast<int>(i);
  }
  require(rep.chosen >= 0, "recognizer settings search: no candidate window trains on every fold");
  RecognizerOptions chosen = candidate_options(all, base, rep.scores[static_cast<size_t>(rep.chosen)].candidate);
  if (report) *report = rep;
  return chosen;
}

std::string OptionSearchReport::summary() const {
  if (chosen < 0) return "";
  const CandidateScore& s = scores[static_cast<size_t>(chosen)];
  char buf[400];
  std::snprintf(buf, sizeof buf,
                "chosen by %s over the %d training streams among %zu settings: window %.2f of the median "
                "duration, %s features, decide from %.0f %% of the window; held out, %d of %d decided once and "
                "right (at %.0f %% of the stream on average), %d ever wrong",
                folds == streams ? "leave-one-out" : (std::to_string(folds) + "-fold cross-validation").c_str(),
                streams, scores.size(), s.candidate.window, s.candidate.relative ? "start-relative" : "absolute",
                100.0 * s.candidate.min_progress, s.clean, s.streams, 100.0 * s.decided_at, s.wrong);
  return buf;
}

}  // namespace tandem::recognise
