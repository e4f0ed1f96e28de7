#pragma once
/// @file
/// The iProMP baseline (tandem/eval/promp.hpp) behind the OnlinePredictor interface.

#include <memory>

#include "tandem/eval/online_harness.hpp"
#include "tandem/eval/promp.hpp"

namespace tandem::eval {

class PrompPredictor : public OnlinePredictor {
 public:
  /// @param phase_known  true: condition with the episode's true duration (the "phase known"
  ///                     reference of issue 8); false: estimate it over the scaling grid.
  PrompPredictor(std::shared_ptr<const eval::Promp> model, eval::PrompOnlineOptions options,
                 bool phase_known);
  std::string name() const override;
  void reset(double duration) override;
  bool observe(double t, const Eigen::Ref<const Eigen::VectorXd>& human,
               const Eigen::Ref<const Eigen::VectorXd>& sensor_var) override;
  void command(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd) override;
  /// The last command (scaling and phase used).
  const eval::PrompCommand& last() const { return cmd_; }
  const eval::PrompOnline& online() const { return *online_; }

 private:
  std::shared_ptr<const eval::Promp> model_;
  eval::PrompOnlineOptions options_;
  bool phase_known_;
  std::unique_ptr<eval::PrompOnline> online_;
  eval::PrompCommand cmd_;
};

}  // namespace tandem::eval
