#include "tandem/eval/filter_bank_predictor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "tandem/core/error.hpp"

namespace tandem::eval {

FilterBankPredictor::FilterBankPredictor(const model::TaskModel& task, double period, int joints, int rate_index,
                                         const std::vector<double>& speeds, const std::vector<double>& prior,
                                         double unit_s) {
  require(task.filter != nullptr, "filter bank: the task has no filter model");
  const int D = task.filter->state_dim();
  require(rate_index >= 0 && rate_index < D, "filter bank: the rate index must be a state component");
  require(!speeds.empty() && speeds.size() == prior.size(), "filter bank: one prior weight per speed, at least one");
  const auto K = static_cast<Eigen::Index>(speeds.size());
  log_prior_.resize(K);
  double z = 0.0;
  for (size_t k = 0; k < speeds.size(); ++k) {
    require(std::isfinite(speeds[k]) && speeds[k] > 0.0, "filter bank: speeds must be positive");
    require(std::isfinite(prior[k]) && prior[k] > 0.0, "filter bank: prior weights must be positive");
    z += prior[k];
  }
  for (Eigen::Index k = 0; k < K; ++k) log_prior_(k) = std::log(prior[static_cast<size_t>(k)] / z);
  for (double c : speeds) {
    model::TaskModel t = task;
    t.initial_mean(rate_index) *= c;
    t.initial_cov.row(rate_index) *= c;
    t.initial_cov.col(rate_index) *= c;
    members_.push_back(std::make_unique<FilterPredictor>(std::move(t), period, joints, unit_s));
  }
  w_.resize(K);
  mu_.resize(joints);
  sd_.resize(joints);
  m2_.resize(joints);
  update_weights();
}

void FilterBankPredictor::reset(double duration) {
  for (auto& m : members_) m->reset(duration);
  update_weights();
}

bool FilterBankPredictor::observe(double t, const Eigen::Ref<const Eigen::VectorXd>& human,
                                  const Eigen::Ref<const Eigen::VectorXd>& sensor_var) {
  bool any = false;
  for (auto& m : members_) any = m->observe(t, human, sensor_var) || any;
  return any;
}

void FilterBankPredictor::update_weights() {
  double mx = -std::numeric_limits<double>::infinity();
  for (Eigen::Index k = 0; k < w_.size(); ++k) {
    w_(k) = log_prior_(k) + members_[static_cast<size_t>(k)]->log_evidence();
    mx = std::max(mx, w_(k));
  }
  w_ = (w_.array() - mx).exp();
  w_ /= w_.sum();
}

void FilterBankPredictor::command(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd) {
  if (mean.size() != mu_.size() || sd.size() != mu_.size())
    throw Error("filter bank: command buffers must have " + std::to_string(mu_.size()) + " entries");
  update_weights();
  mean.setZero();
  m2_.setZero();
  for (size_t k = 0; k < members_.size(); ++k) {
    members_[k]->command(t, mu_, sd_);
    const double w = w_(static_cast<Eigen::Index>(k));
    mean += w * mu_;
    m2_.array() += w * (sd_.array().square() + mu_.array().square());
  }
  sd = (m2_.array() - mean.array().square()).max(0.0).sqrt().matrix();
}

}  // namespace tandem::eval
