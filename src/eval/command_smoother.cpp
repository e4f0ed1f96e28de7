#include "tandem/eval/command_smoother.hpp"

#include <cmath>

#include "tandem/core/error.hpp"

namespace tandem::eval {

CommandSmoother::CommandSmoother(OnlinePredictor& method, int joints, double decay)
    : method_(method), smoother_((require(joints >= 1, "command smoother: the command needs at least one DoF"), joints), decay) {
  before_ = Eigen::VectorXd::Zero(joints);
  before_sd_ = Eigen::VectorXd::Zero(joints);
}

void CommandSmoother::reset(double duration) {
  method_.reset(duration);
  smoother_.reset();
  corrected_ = false;
}

void CommandSmoother::reset_episode(const Episode& e) {
  method_.reset_episode(e);
  smoother_.reset();
  corrected_ = false;
}

bool CommandSmoother::observe(double t, const Eigen::Ref<const Eigen::VectorXd>& human,
                              const Eigen::Ref<const Eigen::VectorXd>& sensor_var) {
  if (!corrected_) method_.command(t, before_, before_sd_);  // m⁻: the command before any sample at t
  const bool taken = method_.observe(t, human, sensor_var);
  corrected_ = corrected_ || taken;
  return taken;
}

void CommandSmoother::command(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd) {
  method_.command(t, mean, sd);
  if (corrected_)
    smoother_.correct(before_, mean);
  else
    smoother_.decay();
  corrected_ = false;
  smoother_.apply(0.0, mean, sd);
}

}  // namespace tandem::eval
