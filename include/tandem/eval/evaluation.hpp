#pragma once
/// @file
/// `tandem evaluate` (issue 8): tandem's GP-ADF filter and the iProMP baseline run online on
/// the same recorded episodes in one process, scored by run_online (online_harness.hpp), and
/// written as tables (Markdown + JSON) and figure data (docs/evaluation.md).
///
/// Parts (each can be switched off; sizes can be cut for a quick run):
///  - letters: ../shared/data/thejose5_letters/a_b_pairs, human 'b' → robot 'a', pairs 1–40
///    train, 41–50 test, human seen at every 1st / 5th / 25th sample; time in samples;
///  - warp: the test humans and their ground truth at 0.5×, 0.75×, 1×, 1.5×, 2× speed, every
///    5th sample;
///  - speed: the test humans at constant speeds 0.4–3× and with speeds that change within the
///    motion (SpeedProfile), every sample and every 5th, beside iProMP told the true progress,
///    on the letters, Maeda (per task a model on two thirds of its demonstrations, the other
///    third tested) and the synthetic hand-over (per task 16 generated demonstrations train,
///    8 test; seed `seed`);
///  - degraded: 10 % of the samples dropped, and Gaussian noise of 1× and 3× the
///    demonstrations' noise σ_H (the ProMP fit's pooled ridge residual of each human DoF);
///    every sample due;
///  - maeda: ../shared/data/maeda_handover_3task, leave-one-out per task, human wrist → 7
///    joints on a 0.1 s grid (the filter's step), and task recognition against the fraction of
///    the motion observed (tandem: its Laplace GP recognizer; iProMP: the largest observation
///    likelihood of each task's ProMP, Maeda 2017);
///  - uci: data/uci_chartraj/mrfdepth_a_first50.csv, 50 letters 'a' of one writer: human =
///    the pen's x, robot = its y (40 train, 10 test), every 1st / 5th / 25th sample.

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tandem/filter/tracker.hpp"
#include "tandem/eval/online_harness.hpp"
#include "tandem/io/demonstration.hpp"
#include "tandem/model/training.hpp"
#include "tandem/recognise/task_recognizer.hpp"

namespace tandem::eval {

struct EvaluationOptions {
  std::string shared_data_dir;  ///< ../shared/data (letters, Maeda)
  std::string data_dir;         ///< the repository's data/ (UCI letters)
  bool letters = true, warp = true, degraded = true, maeda = true, uci = true;
  /// The speed part (letters, Maeda, synthetic hand-over): these constant speeds and, with speed_profiles, a sinusoidal
  /// speed 1 + 0.5 sin 2πs, a ramp 0.5× → 2× and a stop of 20 % of the duration at half-way,
  /// each seen at every speed_strides-th sample.
  bool speed = true;
  std::vector<double> speed_constants{0.4, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0};
  bool speed_profiles = true;
  std::vector<int> speed_strides{1, 5};
  /// The speed part's hand-over sets: generated demonstrations per task (the first two thirds
  /// train, the rest test), and Maeda's demonstrations per task used (0: all).
  int speed_handover_demos = 24;
  int speed_maeda_demos = 0;
  int letters_train = 40;       ///< pairs 1 … letters_train train
  int letters_test = 10;        ///< the next ones test (41 … 50 by default)
  std::vector<int> strides{1, 5, 25};
  std::vector<double> speeds{0.5, 0.75, 1.0, 1.5, 2.0};
  int warp_stride = 5;
  double drop_fraction = 0.1;
  std::vector<double> noise_levels{1.0, 3.0};
  int maeda_folds = 0;          ///< leave-one-out folds per task (0: all demonstrations)
  std::vector<double> fractions{0.1, 0.2, 0.3, 0.5, 0.7, 1.0};
  /// true: the Maeda task recognition's recognizer also trains on each stream's beginning at its
  /// window's feature points (recognise::RecognizerOptions::point_fills; `tandem evaluate
  /// --recognizer-point-fills`). Off by default: docs/recognition.md "Early windows" says why.
  bool recognizer_point_fills = false;
  /// The Maeda recognizer with classifiers for partly filled windows (recognise::
  /// RecognizerOptions::partial_classifiers; `tandem evaluate --recognizer-partial-classifiers`).
  bool recognizer_partial_classifiers = false;
  /// The Maeda recognizer's later window (recognise::RecognizerOptions::later_offset; `tandem
  /// evaluate --recognizer-later-window`, 0: none).
  double recognizer_later_window = recognise::RecognizerOptions{}.later_offset;
  int letters_points = 300;     ///< N ≤ this for f and h (letters, UCI)
  int maeda_points = 100;
  int letters_filter_stride = 1;  ///< filter step in samples (letters, UCI)
  int maeda_filter_stride = 10;   ///< filter step in samples (Maeda, 0.01 s each)
  /// γ of the command-smoother rows (CommandSmoother over tandem's filter and over iProMP,
  /// letters and warp): 0.5, a half-life of one step.
  double smoother_decay = 0.5;
  /// Every tandem model trained with rate modes of this changing walk
  /// (TrainOptions::rate_modes_walk; `tandem evaluate --rate-modes X`). 0: one filter (default).
  double rate_modes_walk = 0.0;
  /// Every tandem predictor's innovation gate (FilterPredictor::set_gate_settings): its
  /// false-alarm rate (0: off) and phase-slip shift (0: off), tandemd's defaults unless
  /// `tandem evaluate --gate-false-alarm / --gate-phase-slip` say otherwise (an A/B of the gate).
  double gate_false_alarm = filter::InnovationGate::kDefaultFalseAlarm;
  double gate_phase_slip = filter::InnovationGate::kDefaultPhaseSlip;
  unsigned long long seed = 1;
  std::string validate() const;  ///< empty when valid
};

/// The training settings of every tandem model `tandem evaluate` trains: `tandem train`'s
/// default model (style state, phase rate) with cheap GPMP/GP settings (one restart, a 50-point
/// grid; those of test/model/test_shared_data_eval.cpp); N ≤ max_points, filter step `stride`
/// samples; rate modes of changing walk `rate_modes_walk` (0: none; TrainOptions::rate_modes_walk).
model::TrainOptions evaluation_train_options(int max_points, int stride, double rate_modes_walk = 0.0);

/// Episodes as paired demonstrations for training (DoF names `human_dofs`, `robot_dofs`;
/// velocities estimated as load_demonstration_csv does). Replaces `human` and `robot`.
void episodes_to_demonstrations(const std::vector<Episode>& episodes, const std::vector<std::string>& human_dofs,
                                const std::vector<std::string>& robot_dofs, std::vector<io::Demonstration>& human,
                                std::vector<io::Demonstration>& robot);

/// Runs the enabled parts; `log` receives one line per finished piece (may be empty).
/// The result holds "rows" (one per part, condition and method with every OnlineMetrics
/// field), "recognition" rows, "figures" (trace data) and "settings"/"timing".
/// @throws tandem::Error on invalid options or a missing / bad data file.
nlohmann::json run_evaluation(const EvaluationOptions& options,
                              const std::function<void(const std::string&)>& log = {});

/// The Markdown tables of a result.
std::string evaluation_markdown(const nlohmann::json& result);

/// Writes `dir`/evaluation.json and `dir`/evaluation.md (creates `dir`).
void write_evaluation(const nlohmann::json& result, const std::string& dir);

}  // namespace tandem::eval
