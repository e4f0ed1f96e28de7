#pragma once
/// @file
/// Multi-task recognition from the beginning of a human observation stream (math-spec §8,
/// docs/recognition.md): speed-invariant window features (features.hpp), one Laplace GP
/// classifier per task against the rest (laplace_gpc.hpp), and an online decision with a
/// confidence threshold, hysteresis and an "unknown" outcome.
///
/// Two outputs per update, named so that they are not confused:
///  - `probability` η_c = P(task c | x) from task c's own one-vs-rest classifier (C8). The η_c
///    come from independent models and do **not** sum to 1; they are what the decision uses.
///  - `distribution` η_c / Σ_c' η_c': a heuristic normalised distribution over the known tasks
///    (sums to 1, carries no "unknown" mass); for display only.
///
/// Design (STYLE.md §2): TaskRecognizer is immutable; RecognizerWorkspace holds one stream's
/// state; observe(model, ws, y) allocates nothing and never throws on a bad sample value (it
/// returns a status and keeps the state); it throws tandem::Error only on a size mismatch.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "tandem/io/demonstration.hpp"
#include "tandem/recognise/features.hpp"
#include "tandem/recognise/laplace_gpc.hpp"

namespace tandem::recognise {

/// Decision value meaning "no task passes the rule".
inline constexpr int kUnknownTask = -1;

/// The online decision rule. With η the per-task probabilities and b = argmax_c η_c:
///  - while the window is less than `min_progress` full: unknown;
///  - a task d decided before is kept while η_d ≥ `release` (hysteresis), unless another task b
///    has η_b ≥ `threshold` and η_b > η_d, which takes over;
///  - otherwise b is decided if η_b ≥ `threshold`, else unknown.
/// threshold > 0.5 is required: far from all training data every η_c falls back to the prior
/// value 0.5, and such a stream must come out unknown.
struct DecisionRule {
  double threshold = 0.6;     ///< in (0.5, 1)
  double release = 0.55;      ///< in (0, threshold]
  double min_progress = 0.3;  ///< in [0, 1]
  /// Empty when valid, else the reason.
  std::string validate() const;
};

/// The rule itself: the decision after an update with per-task probabilities `eta` (dim C),
/// window fill `progress` and the decision `previous` before it. Pure, allocation-free.
int decide(const DecisionRule& rule, const Eigen::Ref<const Eigen::VectorXd>& eta, double progress,
           int previous);

/// Training configuration.
struct RecognizerOptions {
  FeatureOptions features;
  GpcTrainOptions gpc;
  /// true: one length-scale per observation channel, shared by the M window points (F + 1
  /// hyper-parameters per task); false: one per feature (M·F + 1).
  bool tie_length_scales = true;
  DecisionRule decision;
  ProbabilityApprox approx = ProbabilityApprox::mackay;
  /// true: the window, feature frame, min_progress and dead band above are replaced by the ones
  /// a cross-validation over the training streams picks (option_search.hpp); `tandem train`
  /// does this unless one of those settings is given on its command line.
  bool search = false;
  /// Window fills in (0, 1): each training stream also gives the features of its beginning at
  /// each of these fills (the online features then: unreached points hold the latest sample),
  /// labelled with its task, so the classifiers know partly filled windows (early decisions).
  std::vector<double> prefix_fills;
  /// true: each training stream also gives its beginning at the fills where the window reaches
  /// each of its inner feature points, j / (M − 1) for j = 1 … M − 2 (M − 2 more rows per
  /// stream; with prefix_fills, both), so that the classifiers know each partly filled window the
  /// online features pass through (docs/recognition.md "Early windows"; the training rows grow
  /// (M − 1)-fold). Off by default (`tandem recognizer-train --point-fills`, `tandem
  /// train --recognizer-point-fills`, `tandem evaluate --recognizer-point-fills`): on Maeda it
  /// trades later decisions and one early wrong one for the early argmax.
  bool point_fills = false;
  /// true: beside the classifiers of the complete windows (trained as above), a second set of
  /// classifiers (one per task, their own hyper-parameters) for partly filled windows, trained
  /// on every stream's beginning at each fill where its window reaches an inner feature point,
  /// j / (M − 1) for j = 1 … M − 2 (and at `prefix_fills`); online, η comes from it while the
  /// window fills and from the complete windows' classifiers once it is full
  /// (TaskRecognizer::classifiers_at). So the complete windows' classifiers are exactly those
  /// without the option, and the early ones learn only early windows (docs/recognition.md
  /// "Early windows"). Off by default (`--partial-classifiers`).
  bool partial_classifiers = false;
  /// > 0: a second window later in the motion, with its own classifiers (docs/recognition.md "A
  /// later window"). It starts at the point of the path where the first window has counted
  /// `later_offset` × L_w (interpolated between the samples around it, so it starts at the same
  /// point whatever the person's speed and the sampling), its path length is calibrated as the first's (FeatureOptions, on the
  /// streams from that point on; start-relative features are relative to that point), and it is
  /// trained on the same fills. Online each window
  /// applies the decision rule to its own η; the outcome is the later window's decision where
  /// the first has none or once the later window is complete, else the first's. Not trained
  /// (RecognizerTrainReport::no_later_window says why) when a task has no stream that goes on
  /// after its start. 0: none. In [0, 1]; default 1: the later window is the stretch of
  /// path after the first (`--later-window`; docs/recognition.md "A later window" says why).
  double later_offset = 1.0;
};

/// The window fills training adds rows at (RecognizerOptions::prefix_fills and, with
/// point_fills, j / (M − 1) for j = 1 … M − 2), ascending, each once.
std::vector<double> training_fills(const RecognizerOptions& options);

/// The human demonstrations of one task.
struct TaskData {
  std::string name;
  std::vector<io::Demonstration> demos;  ///< human observation streams (positions used)
};

/// What training found (per task c, in task order).
struct RecognizerTrainReport {
  std::vector<double> log_evidence;  ///< (C5) at the trained hyper-parameters
  std::vector<int> iterations;       ///< L-BFGS iterations
  int incomplete_windows = 0;        ///< training demos whose whole stream is shorter than L_w
  std::string selection;             ///< RecognizerOptions::search: why these settings (else "")
  /// Why a later window was asked for (RecognizerOptions::later_offset > 0) but not trained:
  /// a task none of whose streams goes on after its start (the first window covers them). The
  /// recognizer then has the first window only. "" otherwise.
  std::string no_later_window;
};

/// A recognizer's second window (RecognizerOptions::later_offset).
struct LaterWindow {
  double offset = 0.0;                  ///< path [observation units] the first window counts before it starts, in (0, L_w]
  FeatureWindow window;                 ///< its own calibrated window (the first's channel count)
  std::vector<LaplaceGpc> classifiers;  ///< one per task, on its own training rows
  Eigen::VectorXi train_task;           ///< the task of each of those rows
};

/// The trained recognizer. Immutable.
class TaskRecognizer {
 public:
  /// Assembles a recognizer from its parts and checks them: at least one task, unique
  /// non-empty names, one classifier per task, each over the window's feature dimension M·F and
  /// the same training inputs, labels +1 exactly for the rows of its task (`train_task`, dim N,
  /// values 0..C−1), a valid window and rule. Throws tandem::Error with the reason.
  TaskRecognizer(std::vector<std::string> names, FeatureWindow window,
                 std::vector<LaplaceGpc> classifiers, Eigen::VectorXi train_task,
                 DecisionRule rule, ProbabilityApprox approx);

  int tasks() const { return static_cast<int>(names_.size()); }  ///< C
  const std::vector<std::string>& task_names() const { return names_; }
  /// Task index of `name`, or kUnknownTask.
  int task_index(const std::string& name) const;
  const FeatureWindow& window() const { return window_; }
  const LaplaceGpc& classifier(int c) const { return classifiers_[static_cast<size_t>(c)]; }
  /// The complete windows' classifiers, one per task.
  const std::vector<LaplaceGpc>& classifiers() const { return classifiers_; }
  const DecisionRule& rule() const { return rule_; }
  ProbabilityApprox approx() const { return approx_; }
  /// Training features (N×M·F, shared by all classifiers) and the task of each row (dim N).
  const Eigen::MatrixXd& training_features() const { return classifiers_.front().inputs(); }
  const Eigen::VectorXi& training_tasks() const { return train_task_; }

  /// η_c (dim C) for a feature vector (dim M·F), from the complete windows' classifiers. Allocates a workspace; not for the
  /// real-time path. Throws tandem::Error on a wrong size or a non-finite feature.
  Eigen::VectorXd probabilities(const Eigen::VectorXd& features) const;

  /// A copy with another decision rule (validated).
  TaskRecognizer with_rule(const DecisionRule& rule) const;
  /// The classifiers for partly filled windows (RecognizerOptions::partial_classifiers), one
  /// per task; empty when the complete windows' classifiers serve every fill.
  const std::vector<LaplaceGpc>& partial_classifiers() const { return partial_; }
  /// The task of each training row of the partial classifiers.
  const Eigen::VectorXi& partial_training_tasks() const { return partial_task_; }
  /// A copy with these partial-window classifiers (empty: none), checked as the complete set is
  /// (one classifier per task over the window's dimension, the same training rows, labels +1
  /// exactly for the rows of its task). Throws tandem::Error with the reason.
  TaskRecognizer with_partial_classifiers(std::vector<LaplaceGpc> classifiers, Eigen::VectorXi train_task) const;
  /// The classifiers η comes from at window fill `progress`: the partial-window ones while the
  /// window fills (progress < 1) if there are any, else the complete windows'.
  const std::vector<LaplaceGpc>& classifiers_at(double progress) const {
    return partial_.empty() || progress >= 1.0 ? classifiers_ : partial_;
  }
  /// True when the recognizer has a second, later window (RecognizerOptions::later_offset).
  bool has_later() const { return !later_.classifiers.empty(); }
  /// The later window (offset 0 and no classifiers when there is none).
  const LaterWindow& later() const { return later_; }
  /// A copy with this later window (no classifiers: none), checked as the complete set is over its
  /// own window, which must have the first's channel count and an offset in (0, L_w]. Throws
  /// tandem::Error with the reason.
  TaskRecognizer with_later(LaterWindow later) const;
  /// The largest training-row count over the classifier sets (the workspace's size).
  int max_training_rows() const;
  /// How the settings were chosen (RecognizerTrainReport::selection; "" when given by the user).
  const std::string& selection() const { return selection_; }
  /// A copy carrying that provenance text.
  TaskRecognizer with_selection(std::string selection) const;

 private:
  std::vector<std::string> names_;
  FeatureWindow window_;
  std::vector<LaplaceGpc> classifiers_;
  Eigen::VectorXi train_task_;
  std::vector<LaplaceGpc> partial_;
  Eigen::VectorXi partial_task_;
  LaterWindow later_;
  DecisionRule rule_;
  ProbabilityApprox approx_;
  std::string selection_;
  void check_set(const std::vector<LaplaceGpc>& set, const Eigen::VectorXi& train_task, int dim,
                 const std::string& which) const;
};

/// Trains one classifier per task (one-vs-rest) on window features of all demonstrations.
/// Throws tandem::Error on fewer than 2 tasks, a task without demonstrations, duplicate or
/// empty names, mismatched channel counts, invalid options or a failed training.
TaskRecognizer train_task_recognizer(const std::vector<TaskData>& tasks,
                                     const RecognizerOptions& options = {},
                                     RecognizerTrainReport* report = nullptr);

/// One stream's online state, sized from a recognizer. Public fields are outputs (read them
/// after observe()); they change only through observe() and reset().
class RecognizerWorkspace {
 public:
  explicit RecognizerWorkspace(const TaskRecognizer& model);
  /// True when sized for this model.
  bool fits(const TaskRecognizer& model) const;
  /// Starts a new stream: no samples, probabilities 0.5 (the prior), decision unknown.
  void reset();

  FeatureTracker tracker;          ///< the (first) window's features so far
  FeatureTracker later_tracker;    ///< the later window's (sized as the first's when there is none; unused then)
  GpcWorkspace gpc;                ///< prediction scratch
  /// dim C: η_c, one-vs-rest, do NOT sum to 1: the η of the window whose decision is the outcome.
  Eigen::VectorXd probability;
  Eigen::VectorXd distribution;    ///< dim C: η normalised to sum 1 (heuristic, display only)
  Eigen::VectorXd first_probability;  ///< dim C: the first window's η
  Eigen::VectorXd later_probability;  ///< dim C: the later window's η (0.5 until it starts)
  Eigen::VectorXd later_from;         ///< dim F: scratch, where the later window starts
  int first_decision = kUnknownTask;  ///< the rule on the first window's η
  int later_decision = kUnknownTask;  ///< the rule on the later window's η
  /// The outcome: later_decision where first_decision is unknown or the later window is complete
  /// (it overrides the first once it has seen its whole stretch), else first_decision.
  int decision = kUnknownTask;
  int updates = 0;                 ///< accepted observations since reset
};

/// Outcome of observe().
enum class ObserveCode {
  ok = 0,                  ///< sample accepted; probabilities and decision updated
  non_finite_observation,  ///< y has NaN/Inf: rejected, workspace unchanged
};

/// Text for an ObserveCode.
const char* describe(ObserveCode code);

struct ObserveResult {
  ObserveCode code = ObserveCode::ok;
  int decision = kUnknownTask;  ///< the decision after this sample
  bool changed = false;         ///< the decision differs from the one before this sample
  double progress = 0.0;        ///< window fill in [0, 1]
  bool ok() const { return code == ObserveCode::ok; }
};

/// Adds one observation y (dim F) to the stream: extends the window features (until complete),
/// updates η (from TaskRecognizer::classifiers_at the new fill) and the normalised
/// distribution, applies the decision rule; the same for the later window once the first has
/// counted its offset. Allocation-free, O(C·(N·M·F + N²)) per window while it fills, O(C) after.
/// @throws tandem::Error if ws does not fit the model or y has the wrong size (nothing changed).
ObserveResult observe(const TaskRecognizer& model, RecognizerWorkspace& ws,
                      const Eigen::Ref<const Eigen::VectorXd>& y);

/// Checks a whole stream (rows of `positions`, T×F) for recognise_stream(): throws tandem::Error
/// on fewer than 2 rows ("observation window too short"), a column count other than the
/// recognizer's or a non-finite value.
void check_stream(const TaskRecognizer& model, const Eigen::MatrixXd& positions);

/// Runs a whole stream (rows of `positions`, T×F) through a fresh workspace and returns the
/// final state; when `per_step` is not null it receives T×C per-step probabilities η and
/// `decisions` (if not null) the T per-step decisions. Throws tandem::Error on fewer than 2
/// rows ("observation window too short"), a wrong column count or a non-finite value; nothing
/// is computed then.
RecognizerWorkspace recognise_stream(const TaskRecognizer& model, const Eigen::MatrixXd& positions,
                                     Eigen::MatrixXd* per_step = nullptr,
                                     Eigen::VectorXi* decisions = nullptr);

}  // namespace tandem::recognise
