#pragma once
/// @file
/// A command smoother over any online method (an option of `tandem evaluate`, docs/evaluation.md
/// "Command smoother"): each correction an observation makes to the method's command is passed
/// on to the robot over the following steps instead of at once. The method itself is untouched
/// (tandem's belief, iProMP's plan); only the commanded path is.
///
/// The arithmetic is filter::CorrectionSmoother's (tandem/filter/correction_smoother.hpp), the
/// daemon's own: at each command, a correction taken since the previous command (m⁻, the
/// method's command for t before the observation, against its command after it) gives
/// r ← γ (r + (m⁻ − m)), no correction r ← γ r, and the command is m + r with sd √(σ² + r²).
///
/// observe() and command() allocate nothing after construction.

#include <Eigen/Core>
#include <string>

#include "tandem/eval/online_harness.hpp"
#include "tandem/filter/correction_smoother.hpp"

namespace tandem::eval {

class CommandSmoother : public OnlinePredictor {
 public:
  /// @param method  the method smoothed; must outlive the smoother (not owned).
  /// @param joints  Q, the command's dimension (the method's).
  /// @param decay   γ in [0, 1).
  /// @throws tandem::Error on Q < 1 or γ outside [0, 1).
  CommandSmoother(OnlinePredictor& method, int joints, double decay);
  std::string name() const override { return method_.name() + " + command smoother (option)"; }
  void reset(double duration) override;
  /// Forwards the whole episode (a method that reads more than its duration, e.g. the
  /// true-phase reference, gets it), then starts the smoother over as reset() does.
  void reset_episode(const Episode& e) override;
  /// Takes the method's command for t before passing the sample on (m⁻ above).
  bool observe(double t, const Eigen::Ref<const Eigen::VectorXd>& human,
               const Eigen::Ref<const Eigen::VectorXd>& sensor_var) override;
  void command(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd) override;
  /// The offset r still owed to the robot after the last command.
  const Eigen::VectorXd& offset() const { return smoother_.offset(); }

 private:
  OnlinePredictor& method_;
  filter::CorrectionSmoother smoother_;
  bool corrected_ = false;  // an observation was taken since the last command
  Eigen::VectorXd before_, before_sd_;
};

}  // namespace tandem::eval
