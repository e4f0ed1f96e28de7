// tandemd: the real-time daemon. Human poses in over LCM, validated YuMi joint targets out.
// A thin front end: settings from an optional JSON file, then flags on top, then
// tandem::transport::Daemon. Exit codes: 0 clean stop, 1 runtime failure, 2 bad usage/config.
#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <exception>
#include <string>

#include "tandem/core/error.hpp"
#include "tandem/transport/daemon.hpp"

namespace {
std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }
}  // namespace

int main(int argc, char** argv) {
  using tandem::transport::DaemonConfig;
  CLI::App app{"tandemd " TANDEM_VERSION ": human poses in over LCM, validated YuMi joint targets out"};
  std::string config_file;
  app.add_option("--config", config_file, "JSON file of settings (flags given here override it)");
  // Flags are parsed into a separate copy and applied over the file, so a flag always wins.
  DaemonConfig f;
  std::string policy, publish;
  app.add_option("--model", f.model, "model bundle written by `tandem train`");
  app.add_option("--task", f.task, "task to run, or \"auto\"")->capture_default_str();
  app.add_option("--urdf", f.urdf, "URDF for validation (default: the installed yumi.urdf)");
  app.add_option("--lcm-url", f.lcm_url, "LCM provider URL")->capture_default_str();
  app.add_option("--channel-pose", f.channel_pose)->capture_default_str();
  app.add_option("--channel-target", f.channel_target)->capture_default_str();
  app.add_option("--channel-belief", f.channel_belief)->capture_default_str();
  app.add_option("--channel-status", f.channel_status)->capture_default_str();
  app.add_option("--rate-hz", f.rate_hz, "control loop rate")->capture_default_str();
  app.add_option("--status-rate-hz", f.status_rate_hz)->capture_default_str();
  app.add_option("--publish", publish, "when in its period a target goes out: pose (on arrival, default) or tick")
      ->check(CLI::IsMember({"pose", "tick"}));
  app.add_option("--max-pose-age-s", f.max_pose_age_s, "older poses are stale")->capture_default_str();
  app.add_option("--max-future-s", f.max_future_s, "tolerated clock skew")->capture_default_str();
  app.add_option("--predict-after-s", f.tracking.predict_after_s, "no pose this long: predict only")
      ->capture_default_str();
  app.add_option("--lost-after-s", f.tracking.lost_after_s, "no pose this long: hold, human lost")
      ->capture_default_str();
  app.add_option("--run-for-s", f.run_for_s, "stop after this long (0: until SIGINT/SIGTERM)")
      ->capture_default_str();
  app.add_option("--policy", policy, "on a limit violation: clamp or hold")->check(CLI::IsMember({"clamp", "hold"}));
  app.add_option("--accel-limit", f.accel_limit, "rad/s^2, every joint")->capture_default_str();
  app.add_option("--limit-margin", f.limit_margin, "rad kept from each position limit")->capture_default_str();
  app.add_option("--workspace-min", f.workspace_min, "TCP box lower corner in yumi_body [m]")->expected(3);
  app.add_option("--workspace-max", f.workspace_max, "TCP box upper corner [m]")->expected(3);
  app.add_option("--rest", f.rest, "14 rest joint positions [rad]")->expected(14);
  app.add_option("--realtime", f.realtime, "try SCHED_FIFO and mlockall")->capture_default_str();
  app.add_option("--priority", f.priority, "SCHED_FIFO priority")->capture_default_str();
  app.add_option("--filter-threads", f.filter_threads, "threads of a filter step (1 or 2)")->capture_default_str();
  app.add_option("--spin-us", f.spin_us, "busy-wait window around an expected pose [us] (0: sleep)")->capture_default_str();
  app.add_option("--smooth-corrections", f.correction_decay,
                 "command smoother decay in [0, 1): each correction reaches the targets (1 - g) at once, the rest over "
                 "the next filter steps (0: off)")
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }

  DaemonConfig cfg;
  try {
    if (!config_file.empty()) tandem::transport::load_config_file(config_file, cfg);
    // Apply every flag that was given on the command line.
    auto given = [&](const char* name) { return app.get_option(name)->count() > 0; };
    if (given("--model")) cfg.model = f.model;
    if (given("--task")) cfg.task = f.task;
    if (given("--urdf")) cfg.urdf = f.urdf;
    if (given("--lcm-url")) cfg.lcm_url = f.lcm_url;
    if (given("--channel-pose")) cfg.channel_pose = f.channel_pose;
    if (given("--channel-target")) cfg.channel_target = f.channel_target;
    if (given("--channel-belief")) cfg.channel_belief = f.channel_belief;
    if (given("--channel-status")) cfg.channel_status = f.channel_status;
    if (given("--rate-hz")) cfg.rate_hz = f.rate_hz;
    if (given("--status-rate-hz")) cfg.status_rate_hz = f.status_rate_hz;
    if (given("--publish"))
      cfg.publish = publish == "tick" ? tandem::runtime::PublishMode::tick : tandem::runtime::PublishMode::on_pose;
    if (given("--max-pose-age-s")) cfg.max_pose_age_s = f.max_pose_age_s;
    if (given("--max-future-s")) cfg.max_future_s = f.max_future_s;
    if (given("--predict-after-s")) cfg.tracking.predict_after_s = f.tracking.predict_after_s;
    if (given("--lost-after-s")) cfg.tracking.lost_after_s = f.tracking.lost_after_s;
    if (given("--run-for-s")) cfg.run_for_s = f.run_for_s;
    if (given("--policy"))
      cfg.policy = policy == "hold" ? tandem::transport::LimitPolicy::hold : tandem::transport::LimitPolicy::clamp;
    if (given("--accel-limit")) cfg.accel_limit = f.accel_limit;
    if (given("--limit-margin")) cfg.limit_margin = f.limit_margin;
    if (given("--workspace-min")) cfg.workspace_min = f.workspace_min;
    if (given("--workspace-max")) cfg.workspace_max = f.workspace_max;
    if (given("--rest")) cfg.rest = f.rest;
    if (given("--realtime")) cfg.realtime = f.realtime;
    if (given("--priority")) cfg.priority = f.priority;
    if (given("--filter-threads")) cfg.filter_threads = f.filter_threads;
    if (given("--spin-us")) cfg.spin_us = f.spin_us;
    if (given("--smooth-corrections")) cfg.correction_decay = f.correction_decay;
    cfg.validate();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tandemd: %s\n", e.what());
    return 2;
  }

  try {
    tandem::transport::Daemon daemon(cfg);
    std::fputs(daemon.startup_report().c_str(), stderr);
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    const int rc = daemon.run(g_stop);
    std::fprintf(stderr, "tandemd: stopped\n");
    return rc;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tandemd: %s\n", e.what());
    return 1;
  }
}
