#pragma once
/// @file
/// Generator of synthetic YuMi hand-over demonstrations (docs/model.md, "Synthetic hand-over
/// data"): a human hand approaches a meeting point along varied paths at uneven speeds, and
/// the right YuMi arm (7 joints, URDF names, chain order 1, 2, 7, 3, 4, 5, 6) reaches to meet
/// it. Joint-space motion, no inverse kinematics: the arm moves from a rest pose to a meeting
/// pose that depends linearly on the meeting point, with its progress tied to the hand's
/// progress (it starts when the hand has covered 10 % of its path and arrives when the hand
/// reaches 95 %). Every joint stays inside the limits of yumi-kinematics.md §3 with a margin.
/// Deterministic for a given seed (std::mt19937_64, no global state).

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace tandem::eval {

struct SyntheticHandoverOptions {
  int demos_per_task = 8;
  double period = 0.05;          ///< [s] between rows
  double hand_noise_sd = 0.002;  ///< [m] tracking noise on the hand positions
  std::uint64_t seed = 1;
  std::string validate() const;  ///< empty when valid
};

/// One generated demonstration.
struct SyntheticDemo {
  std::string task;
  Eigen::VectorXd time;   ///< T, seconds from 0
  Eigen::MatrixXd hand;   ///< T×3 hand position in yumi_body [m]
  Eigen::MatrixXd joints; ///< T×7 right-arm joint angles [rad], chain order
};

/// The task labels ("handover_mid", "handover_low") and the joint names, chain order.
const std::vector<std::string>& synthetic_handover_tasks();
const std::array<std::string, 7>& yumi_right_arm_joints();
/// Lower and upper limits of the right arm [rad], chain order (yumi-kinematics.md §3.3).
const std::array<double, 7>& yumi_right_arm_lower();
const std::array<double, 7>& yumi_right_arm_upper();

std::vector<SyntheticDemo> generate_synthetic_handover(const SyntheticHandoverOptions& options);

/// Writes `<task>_<NN>.csv` (columns t_s, hand_x, hand_y, hand_z, then the joint names) and
/// `manifest.json` into `folder` (created if missing). Returns the manifest path.
std::string write_synthetic_handover(const std::vector<SyntheticDemo>& demos,
                                     const SyntheticHandoverOptions& options,
                                     const std::string& folder);

}  // namespace tandem::eval
