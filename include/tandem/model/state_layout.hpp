#pragma once
/// @file
/// The layout of the filter's hidden state ξ = [q | q̇ | s | ρ | z] (docs/model.md "Bundle
/// schema", "Style state"): J joint positions q, optionally their J velocities q̇ [unit/s],
/// optionally the normalised phase s ∈ [0, 1], optionally the phase rate ρ (phase advance per
/// filter step, only with the phase), and L latent style coordinates z (only with the phase and
/// its rate), in this order. One type names every component's index, so no caller computes
/// them by hand; the model file stores it as one object ("state_layout", bundle.hpp).
///
/// An absent component's index is −1 (phase_index, rate_index, velocity_index); an index asked
/// for a joint outside [0, J) throws tandem::Error. The accessors assume a valid layout
/// (validate() empty); Bundle::check() and training check it.

#include <string>
#include <utility>
#include <vector>

namespace tandem::model {

struct StateLayout {
  int joints = 0;           ///< J ≥ 1
  bool velocities = false;  ///< q̇ after q ("positions+velocities")
  bool phase = false;       ///< s after the joints (and velocities)
  bool rate = false;        ///< ρ after s (needs the phase)
  int style = 0;            ///< L ∈ [0, kMaxStyle] style coordinates after ρ (L > 0 needs the rate)

  static constexpr int kMaxStyle = 16;

  /// D = J (·2 with velocities) + phase + rate + L.
  int dim() const;
  /// The leading components that are joint positions and velocities: J, or 2J with velocities.
  int joint_dims() const;
  /// Index of joint j's position: j. Throws tandem::Error unless 0 ≤ j < J.
  int joint_index(int j) const;
  /// Index of joint j's velocity: J + j, or −1 without velocities. Throws unless 0 ≤ j < J.
  int velocity_index(int j) const;
  /// Index of the phase s: joint_dims(), or −1 without a phase.
  int phase_index() const;
  /// Index of the phase rate ρ: joint_dims() + 1, or −1 without a rate.
  int rate_index() const;
  /// The style coordinates as (begin, count): (dim() − L, L); count 0 without a style.
  std::pair<int, int> style_range() const;
  /// Component names for these joint names (J of them, else tandem::Error): the joint names,
  /// "<joint>/velocity", "phase", "phase_rate", "style_1" … "style_L".
  std::vector<std::string> names(const std::vector<std::string>& joint_names) const;
  /// "positions" or "positions+velocities", then "+phase", "+rate", "+L style" as present
  /// (e.g. "positions+phase+rate+2 style"), for messages.
  std::string describe() const;
  /// Empty when valid, else the first reason (J < 1, L out of range, a rate without the phase,
  /// a style without the rate).
  std::string validate() const;

  bool operator==(const StateLayout& o) const {
    return joints == o.joints && velocities == o.velocities && phase == o.phase && rate == o.rate &&
           style == o.style;
  }
  bool operator!=(const StateLayout& o) const { return !(*this == o); }
};

}  // namespace tandem::model
