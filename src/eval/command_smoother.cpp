#include "tandem/eval/command_smoother.hpp"

#include <cmath>

#include "tandem/core/error.hpp"

namespace tandem::eval {

CommandSmoother::CommandSmoother(OnlinePredictor& method, int joints, double decay)
    : method_(method), decay_(decay) {
  require(joints >= 1, "command smoother: the command needs at least one DoF");
  require(std::isfinite(decay) && decay >= 0.0 && decay < 1.0, "command smoother: the decay must be in [0, 1)");
  r_ = Eigen::VectorXd::Zero(joints);
  before_ = Eigen::VectorXd::Zero(joints);
  before_sd_ = Eigen::VectorXd::Zero(joints);
}

void CommandSmoother::reset(double duration) {
  method_.reset(duration);
  r_.setZero();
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
  if (corrected_) r_ += before_ - mean;
  r_ *= decay_;
  corrected_ = false;
  mean += r_;
  sd = (sd.array().square() + r_.array().square()).sqrt().matrix();
}

}  // namespace tandem::eval
