#pragma once
// Recognizer settings and training data for the synthetic hand-over (data/synthetic_handover):
// the two tasks start from one box and differ in where the hand goes, so the features are taken
// relative to the start, over 60 % of the median duration (the hand waits for the first
// 0.2–0.35 s), with a 1 cm dead band (else 2 mm tracking noise of a person standing still fills
// the window), and no decision is taken before the window is 80 % full (a partly filled window
// looks like a person who stopped short, which the classifiers have not seen);
// docs/recognition.md gives the numbers behind this choice. With only
// the 8 shipped demonstrations per task one of them (handover_mid_08) is misrecognised, so the
// task-switching tests train on 30 freshly generated demonstrations per task (another seed) and
// test on the shipped ones, which the recognizer has then never seen.
#include <string>
#include <vector>

#include "tandem/eval/synthetic_handover.hpp"
#include "tandem/recognise/task_recognizer.hpp"

namespace tandem::test {

inline recognise::RecognizerOptions handover_recognizer_options() {
  recognise::RecognizerOptions o;
  o.features.length = 0.6;
  o.features.relative_to_start = true;
  o.features.min_step = 0.01;
  o.decision.min_progress = 0.8;
  return o;
}

/// Human streams of `per_task` generated hand-overs per task (seed 7; the shipped set is seed 1).
inline std::vector<recognise::TaskData> generated_handover_humans(int per_task = 30, std::uint64_t seed = 7) {
  eval::SyntheticHandoverOptions so;
  so.demos_per_task = per_task;
  so.seed = seed;
  std::vector<recognise::TaskData> tasks;
  for (const auto& name : eval::synthetic_handover_tasks()) tasks.push_back({name, {}});
  for (const eval::SyntheticDemo& d : eval::generate_synthetic_handover(so)) {
    io::Demonstration h;
    h.source = "generated " + d.task;
    h.dofs = {"hand_x", "hand_y", "hand_z"};
    h.time = d.time;
    h.position = d.hand;
    h.velocity = Eigen::MatrixXd::Zero(d.hand.rows(), d.hand.cols());
    tasks[d.task == tasks[0].name ? 0 : 1].demos.push_back(std::move(h));
  }
  return tasks;
}

}  // namespace tandem::test
