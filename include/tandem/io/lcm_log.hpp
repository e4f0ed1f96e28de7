#pragma once
/// @file
/// Demonstrations and human observation streams from LCM log files (lcm-logger's format) of
/// tandem's own messages: `tandem::human_pose_t` (the human) and `tandem::robot_joint_state_t`
/// (the robot, for recording demonstrations). Times are the messages' own `utime` (the
/// sender's clock), in seconds from the first human pose kept.
///
/// Reading is strict where it matters and counts the rest: a message on a channel of interest
/// that does not decode (wrong type fingerprint, truncated) is an error naming the event; a
/// human pose with a non-finite position, a non-PSD covariance, or a time not after the
/// previous pose (duplicate, out of order) is skipped and counted; other channels are ignored.
/// The robot state is interpolated linearly at each human pose time; poses outside the robot's
/// time span are dropped (counted).

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "tandem/io/demonstration.hpp"

namespace tandem::io {

inline constexpr const char* kDefaultHumanChannel = "TANDEM_HUMAN_POSE";
inline constexpr const char* kDefaultRobotChannel = "TANDEM_ROBOT_STATE";

/// True when the file starts with the LCM log event magic (0xEDA1DA01, big-endian).
bool is_lcm_log(const std::string& path);

/// The human poses of one log.
struct HumanLog {
  std::string source;
  Eigen::VectorXd time;              ///< T [s], strictly increasing, time(0) = 0
  Eigen::MatrixXd position;          ///< T × 3 [m]
  std::vector<Eigen::Matrix3d> cov;  ///< T position covariances [m²] (Σ_π of each pose)
  std::int64_t t0_us = 0;            ///< utime of the first kept pose [µs since the epoch]
  double t0_s = 0.0;                 ///< the same in seconds
  long skipped_nonfinite = 0, skipped_not_psd = 0, skipped_not_after = 0;
};

/// Reads every human pose on `channel` (of `source_id`, or of any source when < 0).
/// Throws tandem::Error (file and event) if the file cannot be read, a pose does not decode, or
/// fewer than `min_samples` poses remain.
HumanLog read_human_log(const std::string& path, const std::string& channel = kDefaultHumanChannel,
                        int source_id = -1, int min_samples = 3);

/// Which channels and robot joints make a paired demonstration from a log.
struct LcmLogSchema {
  std::string human_channel = kDefaultHumanChannel;
  std::string robot_channel = kDefaultRobotChannel;
  int source_id = -1;               ///< human source, < 0: any
  std::vector<int> robot_indices;   ///< indices into robot_joint_state_t.position[14]
  std::vector<std::string> human_names = {"x", "y", "z"}, robot_names;  ///< DoF names
  int min_samples = 4;
  std::string validate() const;     ///< empty when valid
};

/// A human demonstration (the poses) and the robot's, on the same times. Throws tandem::Error
/// on a bad schema, an unreadable file, a message that does not decode, robot states that are
/// not strictly increasing in time, or too few paired samples.
struct PairedLog {
  Demonstration human, robot;
  long dropped_outside_robot_span = 0;
};
PairedLog read_paired_log(const std::string& path, const LcmLogSchema& schema);

}  // namespace tandem::io
