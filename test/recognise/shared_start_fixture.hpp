#pragma once
// Two synthetic tasks that share the start of their motion and part afterwards, for the
// recognizer tests whose answer is known by construction (test_option_search.cpp,
// test_later_window.cpp): both rise along +c for the first `turn` of the time (± turn_sd), then
// task "x" goes along +x and task "y" along +y; stream r of a task has 30 + length_step·r
// samples at 20 Hz; with wobble > 0 each stream also drifts along a and b by wobble·s (s the
// time fraction, one normal draw per channel) in both tasks alike.
#include <algorithm>
#include <random>
#include <vector>

#include "tandem/recognise/task_recognizer.hpp"

namespace tandem::test {

inline std::vector<recognise::TaskData> shared_start_tasks(unsigned seed, int per_task, double turn, double turn_sd,
                                                          int length_step, double wobble = 0.0) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<recognise::TaskData> tasks{{"x", {}}, {"y", {}}};
  for (int c = 0; c < 2; ++c)
    for (int r = 0; r < per_task; ++r) {
      const int T = 30 + length_step * r;
      io::Demonstration d;
      d.source = "synthetic";
      d.dofs = {"a", "b", "c"};
      d.time = Eigen::VectorXd::LinSpaced(T, 0.0, 0.05 * (T - 1));
      d.position.resize(T, 3);
      const double t_turn = turn + turn_sd * n(rng);
      const double wa = wobble > 0.0 ? wobble * n(rng) : 0.0, wb = wobble > 0.0 ? wobble * n(rng) : 0.0;
      for (int k = 0; k < T; ++k) {
        const double s = static_cast<double>(k) / (T - 1);
        const double up = std::min(s, t_turn), out = std::max(0.0, s - t_turn);
        d.position.row(k) = Eigen::RowVector3d(wa * s + (c == 0 ? out : 0.0), wb * s + (c == 1 ? out : 0.0), up);
      }
      d.velocity = Eigen::MatrixXd::Zero(T, 3);
      tasks[static_cast<size_t>(c)].demos.push_back(d);
    }
  return tasks;
}

}  // namespace tandem::test
