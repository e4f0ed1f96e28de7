#pragma once
/// @file
/// A command smoother over any online method (an option of `tandem evaluate`, docs/evaluation.md
/// "Command smoother"): each correction an observation makes to the method's command is passed
/// on to the robot over the following steps instead of at once. The method itself is untouched
/// (tandem's belief, iProMP's plan); only the commanded path is.
///
/// At an observed step k let m⁻_k be the method's command for t_k before the observation and m_k
/// its command after it (for tandem's filter: the prediction and the posterior mean). The offset
/// still owed to the robot is
///   r_k = γ (r_{k−1} + m⁻_k − m_k)  at an observed step,   r_k = γ r_{k−1}  otherwise,
/// r = 0 at reset, and the command is c_k = m_k + r_k with sd_k = sqrt(σ_k² + r_k²) per DoF (the
/// belief's spread widened by the known offset, so the band still holds the method's mean).
/// A correction Δ thus reaches the robot as (1 − γ) Δ at once and the rest geometrically,
/// (1 − γ) γ^i Δ at the i-th step after it: a half-life of ln 2 / ln(1/γ) steps (γ = 0.5: one
/// step). Between corrections the command moves as the method's does. γ = 0 is the method.
///
/// observe() and command() allocate nothing after construction.

#include <Eigen/Core>
#include <string>

#include "tandem/eval/online_harness.hpp"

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
  /// Takes the method's command for t before passing the sample on (m⁻ above).
  bool observe(double t, const Eigen::Ref<const Eigen::VectorXd>& human,
               const Eigen::Ref<const Eigen::VectorXd>& sensor_var) override;
  void command(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd) override;
  /// The offset r still owed to the robot after the last command.
  const Eigen::VectorXd& offset() const { return r_; }

 private:
  OnlinePredictor& method_;
  double decay_;
  bool corrected_ = false;  // an observation was taken since the last command
  Eigen::VectorXd r_, before_, before_sd_;
};

}  // namespace tandem::eval
