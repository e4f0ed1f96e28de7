#pragma once
/// @file
/// Every setting of tandemd, with its default. The daemon reads an optional JSON config file,
/// then applies command-line flags on top (apps/tandemd). Each field has one entry in the
/// settings table (daemon_settings.hpp): its JSON key is the field's name, its flag the same
/// with '-' for '_', and the table holds its help and its valid values, from which come the
/// file reader, the flags, validate() and docs/daemon.md's table. `validate()` runs once at
/// start-up and names the first bad setting; nothing is checked again in the loop.

#include <array>
#include <string>

#include "tandem/filter/tracker.hpp"
#include "tandem/runtime/publish_clock.hpp"
#include "tandem/runtime/tracking_state.hpp"

namespace tandem::transport {

/// What to do with a target that violates a limit (issue "daemon", validator).
enum class LimitPolicy { clamp, hold };

struct DaemonConfig {
  // ---- inputs
  std::string model;            ///< model bundle (tandem train); required
  std::string task = "auto";    ///< task name, or "auto" to follow the recogniser
  std::string urdf;             ///< URDF for validation; empty = the installed share/tandem/urdf/yumi.urdf
  // ---- LCM
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0";  ///< TTL 0: never leaves the host
  std::string channel_pose = "TANDEM_HUMAN_POSE";
  std::string channel_target = "TANDEM_JOINT_TARGET";
  std::string channel_belief = "TANDEM_TASK_BELIEF";
  std::string channel_status = "TANDEM_STATUS";
  std::string channel_preview = "TANDEM_JOINT_PREVIEW";
  /// One commander per target channel (docs/daemon.md "One commander per channel"): for this long
  /// after start the daemon only listens on its target channel, and commands only if no other
  /// tandemd does [s]. Seeing an older commander's targets (a smaller commander_id) at any time,
  /// it stops publishing targets for good (state "yielded").
  double commander_listen_s = 0.05;
  // ---- timing
  double rate_hz = 250.0;           ///< control loop rate (EGM cycle 4 ms)
  /// When in its period a target is published: on pose arrival ("pose", JSON and flag), or at
  /// the period's end ("tick"). One target per period either way (publish_clock.hpp).
  runtime::PublishMode publish = runtime::PublishMode::on_pose;
  double status_rate_hz = 10.0;     ///< status and task-belief publication rate
  double max_pose_age_s = 0.2;      ///< a pose older than this on arrival is stale
  double max_future_s = 0.02;       ///< a pose dated further in the future is rejected
  runtime::TrackingPolicy tracking; ///< predict-only and human-lost timeouts
  double run_for_s = 0.0;           ///< stop by itself after this long (0 = until a signal)
  // ---- validation
  LimitPolicy policy = LimitPolicy::clamp;
  double accel_limit = 20.0;        ///< rad/s², every joint
  double limit_margin = 0.0;        ///< rad kept away from each position limit
  /// TCP box in yumi_body [m], a coarse guard (docs/validation.md). x reaches back to −0.3 m:
  /// with axis 2 folded the flange passes behind the body's origin (the synthetic hand-overs
  /// reach x = −0.17 m).
  std::array<double, 3> workspace_min{{-0.30, -0.80, -0.05}};
  std::array<double, 3> workspace_max{{0.80, 0.80, 1.00}};
  /// Rest position of the 14 joints (right arm, then left, chain order), used for joints the
  /// model does not drive and as the first target: both arms folded in front of the body
  /// (axis 2 at −130°, axis 7 at ±135°, axis 3 at 30°, axis 5 at 40°), away from self-collision
  /// and where the synthetic hand-over demonstrations start.
  std::array<double, 14> rest{{0.0, -2.268928, 2.356194, 0.523599, 0.0, 0.698132, 0.0,
                               0.0, -2.268928, -2.356194, 0.523599, 0.0, 0.698132, 0.0}};
  // ---- process
  bool realtime = true;             ///< try SCHED_FIFO and mlockall (reported when refused)
  int priority = 80;                ///< SCHED_FIFO priority
  /// Threads of the filter step: 1, or 2 (a worker thread, real time at priority − 2 when
  /// permitted, takes half the moment matching; identical results, about half the step time).
  int filter_threads = 1;
  /// Busy-wait window [µs] of the loop thread around the next pose's expected arrival, when
  /// its target will go out on arrival: awake instead of woken (docs/daemon.md, "Measured");
  /// 0 (default) sleeps. At most 1000; costs up to 2·spin_us of CPU per loop period.
  int spin_us = 0;
  /// Command smoother γ in [0, 1) (ControlLoopOptions::correction_decay, docs/daemon.md
  /// "Smoothed corrections"): each update's correction reaches the targets (1 − γ) at once and
  /// the rest over the next filter steps. 0 (default): the filter's mean.
  double correction_decay = 0.0;
  /// The tracker's innovation gate (ControlLoopOptions::gate_false_alarm, gate_reacquire_s;
  /// docs/filter.md "Innovation gate"): its false-alarm rate (0: off) and the time without an
  /// accepted pose after which it opens for a person who really moved (0: never) [s].
  double gate_false_alarm = filter::InnovationGate::kDefaultFalseAlarm;
  double gate_reacquire_s = filter::InnovationGate::kDefaultReacquireS;
  /// The gate's jump test (ControlLoopOptions::gate_jump_factor; docs/filter.md "Jump test"): 0 off.
  double gate_jump_factor = filter::InnovationGate::kDefaultJumpFactor;
  /// The gate's phase-slip test (ControlLoopOptions::gate_phase_slip; docs/filter.md "Phase slip"): 0 off.
  double gate_phase_slip = filter::InnovationGate::kDefaultPhaseSlip;
  /// The look-ahead preview (joint_preview_t on channel_preview; runtime/preview_planner.hpp,
  /// docs/daemon.md "Look-ahead preview"): K points at the loop period, 0 (default): none; and
  /// how often one is published [Hz].
  int preview_points = 0;
  double preview_rate_hz = 10.0;

  /// "" when every setting is valid, else the first invalid one: "<key>: must be <rule>".
  std::string validate() const;
};

/// Reads a JSON object of the settings (daemon_settings.hpp; the strict reader of
/// core/json_reader.hpp: an unknown key, a wrong type or a non-finite number is an error), then
/// validates the result. Keys absent from the file keep the values already in `cfg`; on any
/// error `cfg` is unchanged.
/// @throws tandem::Error "<path>: tandemd config: <key>: <reason>".
void load_config_file(const std::string& path, DaemonConfig& cfg);

}  // namespace tandem::transport
