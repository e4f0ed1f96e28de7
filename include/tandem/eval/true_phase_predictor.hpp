#pragma once
/// @file
/// The information reference of the speed evaluation: a method that is *told* the person's
/// progress. It wraps a method that knows the phase from the episode's duration (e.g.
/// PrompPredictor with phase_known, whose phase is t / duration): the wrapped method is reset
/// with the recorded motion's duration D and sees each time t as the recorded time phase(t) · D,
/// so its phase is the person's true progress even when their speed changes within the motion
/// (Episode::phase, set by warp_episode). On an episode without `phase` it is the wrapped
/// method unchanged.

#include <string>

#include "tandem/eval/online_harness.hpp"

namespace tandem::eval {

class TruePhasePredictor : public OnlinePredictor {
 public:
  /// @param inner  a method whose phase is t / duration; must outlive this object.
  explicit TruePhasePredictor(OnlinePredictor& inner) : inner_(inner) {}
  std::string name() const override { return inner_.name() + ", true progress"; }
  void reset(double duration) override;
  void reset_episode(const Episode& e) override;
  bool observe(double t, const Eigen::Ref<const Eigen::VectorXd>& human,
               const Eigen::Ref<const Eigen::VectorXd>& sensor_var) override;
  void command(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd) override;

  /// The recorded time the wrapped method sees for episode time t (t itself without a phase).
  double recorded_time(double t) const;

 private:
  OnlinePredictor& inner_;
  Eigen::VectorXd time_, phase_;  ///< the episode's times and true progress (empty: identity)
  double duration_ = 0.0;         ///< the recorded motion's duration
};

}  // namespace tandem::eval
