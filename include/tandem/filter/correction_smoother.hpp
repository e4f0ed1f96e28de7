#pragma once
/// @file
/// The command smoother (docs/daemon.md "Smoothed corrections", docs/evaluation.md "Command
/// smoother"): each correction an observation makes to the commanded joints is passed on to the
/// robot over the following steps instead of at once. The belief itself is untouched; only the
/// commanded path is. One class for the daemon (runtime::ControlLoop) and the evaluation
/// (eval::CommandSmoother, over any online method) alike.
///
/// At an observed step k let m⁻_k be the command for t_k before the observation (for tandem's
/// filter: the prediction's mean) and m_k the command after it (the posterior mean). The offset
/// still owed to the robot is
///   r_k = γ (r_{k−1} + (m⁻_k − m_k))  at a corrected step (correct()),
///   r_k = γ r_{k−1}                    at a step without a correction (decay()),
/// r = 0 at reset. The command at a fraction α ∈ [0, 1] of the way to the next step is
/// c = m + γ^α r with sd √(σ² + (γ^α r)²) (apply(); the band widened by the known offset, so it
/// still holds the method's mean). A correction Δ thus reaches the robot as (1 − γ) Δ at once
/// and the rest geometrically, (1 − γ) γ^i Δ at the i-th step after it: a half-life of
/// ln 2 / ln(1/γ) steps (γ = 0.5: one step). γ = 0 is the method's own command.
///
/// Every call is allocation-free; the size is fixed at construction.

#include <Eigen/Core>

namespace tandem::filter {

class CorrectionSmoother {
 public:
  /// @param dofs   number of commanded components (≥ 0).
  /// @param decay  γ ∈ [0, 1).
  /// @throws tandem::Error on dofs < 0 or γ outside [0, 1).
  CorrectionSmoother(int dofs, double decay);

  double decay_rate() const { return decay_; }
  bool on() const { return decay_ > 0.0; }
  int dofs() const { return static_cast<int>(r_.size()); }
  /// The offset r still owed to the robot.
  const Eigen::VectorXd& offset() const { return r_; }

  /// r = 0.
  void reset() { r_.setZero(); }
  /// A corrected step: r ← γ (r + (before − after)). Sizes must equal dofs() (checked only in
  /// the sense that Eigen asserts in debug builds).
  void correct(const Eigen::Ref<const Eigen::VectorXd>& before, const Eigen::Ref<const Eigen::VectorXd>& after);
  /// A step without a correction: r ← γ r.
  void decay() { r_ *= decay_; }
  /// The command at fraction α of the way to the next step: mean += γ^α r,
  /// sd ← √(sd² + (γ^α r)²) (α ≤ 0: γ^α taken as 1).
  void apply(double alpha, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd) const;

 private:
  double decay_;
  Eigen::VectorXd r_;
};

}  // namespace tandem::filter
