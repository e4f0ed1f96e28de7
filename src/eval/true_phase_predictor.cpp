#include "tandem/eval/true_phase_predictor.hpp"

#include <algorithm>

#include "tandem/core/error.hpp"

namespace tandem::eval {

void TruePhasePredictor::reset(double duration) {
  time_.resize(0);
  phase_.resize(0);
  duration_ = duration;
  inner_.reset(duration);
}

void TruePhasePredictor::reset_episode(const Episode& e) {
  if (e.phase.size() == 0) {
    reset(e.duration());
    return;
  }
  require(e.phase.size() == e.time.size() && e.phase_duration > 0.0,
          "true-phase reference: episode " + e.source + " needs one phase per sample and its recorded duration");
  time_ = e.time;
  phase_ = e.phase;
  duration_ = e.phase_duration;
  inner_.reset(duration_);
}

double TruePhasePredictor::recorded_time(double t) const {
  const Eigen::Index T = time_.size();
  if (T == 0) return t;
  if (t <= time_(0)) return phase_(0) * duration_;
  if (t >= time_(T - 1)) return phase_(T - 1) * duration_;
  const Eigen::Index j = std::upper_bound(time_.data(), time_.data() + T, t) - time_.data() - 1;
  const double a = (t - time_(j)) / (time_(j + 1) - time_(j));
  return ((1 - a) * phase_(j) + a * phase_(j + 1)) * duration_;
}

bool TruePhasePredictor::observe(double t, const Eigen::Ref<const Eigen::VectorXd>& human,
                                 const Eigen::Ref<const Eigen::VectorXd>& sensor_var) {
  return inner_.observe(recorded_time(t), human, sensor_var);
}

void TruePhasePredictor::command(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd) {
  inner_.command(recorded_time(t), mean, sd);
}

}  // namespace tandem::eval
