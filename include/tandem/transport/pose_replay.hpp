#pragma once
/// @file
/// Sends a recorded human (positions over time) as human_pose_t messages in real time: the
/// stand-in for a tracker in demos, benchmarks and tests (`tandem replay`). Each message carries
/// the send time as utime, an increasing seq, an identity orientation and the covariance
/// σ²·I (σ = `sigma`), which tandemd uses as the observation's own uncertainty Σ_π.

#include <Eigen/Core>
#include <atomic>
#include <cstdint>
#include <string>

namespace tandem::transport {

struct ReplayOptions {
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  std::string channel = "TANDEM_HUMAN_POSE";
  double period = 0.01;      ///< time between rows of the recording [s]
  double speed = 1.0;        ///< 2 = twice as fast as recorded
  double sigma = 0.005;      ///< position sd per axis [m] sent as the covariance
  double lead_in_s = 0.0;    ///< wait before the first pose (lets subscribers start)
  std::int32_t source_id = 0;
  std::int64_t first_seq = 0;
};

struct ReplayReport {
  std::int64_t sent = 0;
  double duration_s = 0.0;
  double max_lateness_us = 0.0;  ///< worst delay of a send behind its schedule
};

/// Sends every row of `positions` (T×3, metres, finite) at t₀ + k·period/speed.
/// @throws tandem::Error on a bad argument or when LCM cannot be opened; stops early, without
///         error, when `stop` is set.
ReplayReport replay_poses(const Eigen::MatrixXd& positions, const ReplayOptions& options,
                          const std::atomic<bool>* stop = nullptr);

}  // namespace tandem::transport
