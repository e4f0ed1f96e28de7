#include "tandem/eval/promp_predictor.hpp"

#include "tandem/core/error.hpp"

namespace tandem::eval {

PrompPredictor::PrompPredictor(std::shared_ptr<const eval::Promp> model,
                               eval::PrompOnlineOptions options, bool phase_known)
    : model_(std::move(model)), options_(options), phase_known_(phase_known) {
  require(model_ != nullptr, "ProMP predictor: no model");
  options_.known_duration = 0.0;
  online_ = std::make_unique<eval::PrompOnline>(*model_, options_);
}

std::string PrompPredictor::name() const {
  return phase_known_ ? "iProMP (phase known)" : "iProMP (phase estimated)";
}

void PrompPredictor::reset(double duration) {
  if (phase_known_) {
    eval::PrompOnlineOptions o = options_;
    o.known_duration = duration;
    online_ = std::make_unique<eval::PrompOnline>(*model_, o);
  } else {
    online_->reset();
  }
}

bool PrompPredictor::observe(double t, const Eigen::Ref<const Eigen::VectorXd>& human,
                             const Eigen::Ref<const Eigen::VectorXd>& sensor_var) {
  return online_->observe(t, human, sensor_var);
}

void PrompPredictor::command(double t, Eigen::Ref<Eigen::VectorXd> mean,
                             Eigen::Ref<Eigen::VectorXd> sd) {
  online_->command(t, cmd_);
  mean = cmd_.mean;
  sd = cmd_.sd;
}

}  // namespace tandem::eval
