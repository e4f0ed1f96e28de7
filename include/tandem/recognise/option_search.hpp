#pragma once
/// @file
/// The recognizer settings `tandem train` chooses when the user gives none (docs/recognition.md
/// "Settings chosen at training"): a cross-validation over the training streams only.
///
/// Each candidate is a nominal window (fraction of the median demonstration duration), absolute
/// or start-relative features, and the window fill before a decision (`min_progress`). The
/// dead band is not searched: it is set by rule to a quarter of the feature-point spacing of the
/// candidate's window, L_w / (4 (M − 1)), so that sensor noise at rest fills at most a sliver of
/// the window whatever the units (a recorded stream is smooth at that scale).
///
/// For every candidate, each fold's recognizer is trained on the other folds' streams and runs
/// online over each held-out stream (recognise_stream, the decision rule sample by sample). A
/// held-out stream counts as *clean* when its decisions are unknown until one decision, its own
/// task, that stays; *wrong* when any sample decides another task. The chosen candidate
/// maximises clean − 2·wrong; ties go to the earlier mean decision (fraction of the stream: the
/// more of the motion the robot follows), then to the larger held-out log probability of the
/// true task at the streams' ends (Σ log η, a proper scoring rule), then to the earlier
/// candidate in the grid. Candidates that differ only in min_progress share each fold's
/// recognizer (trained once per window and frame). Folds: leave-one-out up to 24 streams, else 10
/// folds dealt round-robin over the streams in task order (each fold sees every task).
#include <string>
#include <vector>

#include "tandem/recognise/task_recognizer.hpp"

namespace tandem::recognise {

/// One point of the search grid.
struct SearchCandidate {
  double window = 0.3;        ///< nominal window, fraction of the median duration
  bool relative = false;      ///< features relative to the first sample
  double min_progress = 0.3;  ///< window fill before a decision
};

/// The default grid: window {0.3, 0.45, 0.6} × {absolute, relative} × min_progress {0.5, 0.8, 1}.
std::vector<SearchCandidate> default_search_grid();

/// How one candidate did over the folds.
struct CandidateScore {
  SearchCandidate candidate;
  bool trained = false;        ///< false: a fold's training failed (e.g. window too short)
  int streams = 0;             ///< held-out streams run
  int clean = 0;               ///< one decision, the right one, kept
  int wrong = 0;               ///< some sample decided another task
  double decided_at = 1.0;     ///< mean first-decision fraction over the clean streams
  double log_eta = 0.0;        ///< Σ log η of the true task at the streams' ends (a proper score)
  double score() const { return trained ? clean - 2.0 * wrong : -1e300; }
};

/// What the search did; `summary()` is the reason stored in the model.
struct OptionSearchReport {
  int folds = 0;
  int streams = 0;
  std::vector<CandidateScore> scores;  ///< per candidate, in grid order
  int chosen = -1;                     ///< index into scores
  std::string summary() const;
};

/// The base options with the chosen candidate's window, features, min_progress and dead band.
/// Throws tandem::Error when fewer than 2 tasks, a task without demonstrations, or no candidate
/// trains on every fold.
RecognizerOptions search_recognizer_options(const std::vector<TaskData>& tasks, const RecognizerOptions& base,
                                            const std::vector<SearchCandidate>& grid = default_search_grid(),
                                            OptionSearchReport* report = nullptr);

/// The candidate's options on top of `base`, with the dead band L_w / (4 (M − 1)) of the window
/// calibrated on `demos` (no dead band).
RecognizerOptions candidate_options(const std::vector<io::Demonstration>& demos, const RecognizerOptions& base,
                                    const SearchCandidate& c);

}  // namespace tandem::recognise
