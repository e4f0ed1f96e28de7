#include "tandem/transport/daemon_config.hpp"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tandem/core/error.hpp"

namespace tandem::transport {
namespace {

void fail(const std::string& what) { throw Error("tandemd config: " + what); }

bool finite_positive(double v) { return std::isfinite(v) && v > 0.0; }

template <typename T>
void read(const nlohmann::json& j, const char* key, T& out, const std::string& where) {
  const auto it = j.find(key);
  if (it == j.end()) return;
  try {
    out = it->get<T>();
  } catch (const nlohmann::json::exception&) {
    fail(where + ": '" + key + "' has the wrong type (" + it->type_name() + ")");
  }
}

}  // namespace

void DaemonConfig::validate() const {
  if (model.empty()) fail("'model' (a model bundle) is required");
  if (task.empty()) fail("'task' must be a task name or \"auto\"");
  if (lcm_url.empty()) fail("'lcm_url' is empty");
  for (const auto* c : {&channel_pose, &channel_target, &channel_belief, &channel_status})
    if (c->empty()) fail("channel names must not be empty");
  if (!finite_positive(rate_hz) || rate_hz > 5000.0) fail("'rate_hz' must be in (0, 5000]");
  if (!finite_positive(status_rate_hz) || status_rate_hz > rate_hz)
    fail("'status_rate_hz' must be in (0, rate_hz]");
  if (!finite_positive(max_pose_age_s)) fail("'max_pose_age_s' must be > 0");
  if (!(std::isfinite(max_future_s) && max_future_s >= 0.0)) fail("'max_future_s' must be >= 0");
  if (!(std::isfinite(tracking.predict_after_s) && tracking.predict_after_s >= 0.0))
    fail("'predict_after_s' must be >= 0");
  if (!(std::isfinite(tracking.lost_after_s) && tracking.lost_after_s > tracking.predict_after_s))
    fail("'lost_after_s' must be > predict_after_s");
  if (!(std::isfinite(run_for_s) && run_for_s >= 0.0)) fail("'run_for_s' must be >= 0");
  if (!finite_positive(accel_limit)) fail("'accel_limit' must be > 0");
  if (!(std::isfinite(limit_margin) && limit_margin >= 0.0 && limit_margin < 0.5))
    fail("'limit_margin' must be in [0, 0.5) rad");
  for (int i = 0; i < 3; ++i)
    if (!(std::isfinite(workspace_min[i]) && std::isfinite(workspace_max[i]) && workspace_min[i] < workspace_max[i]))
      fail("'workspace_min' must be below 'workspace_max' on every axis");
  for (double r : rest)
    if (!std::isfinite(r)) fail("'rest' must be 14 finite joint positions");
  if (priority < 1 || priority > 99) fail("'priority' must be in [1, 99]");
  if (filter_threads != 1 && filter_threads != 2) fail("'filter_threads' must be 1 or 2");
  if (spin_us < 0 || spin_us > 1000) fail("'spin_us' must be in [0, 1000]");
  if (!(correction_decay >= 0.0 && correction_decay < 1.0)) fail("'correction_decay' must be in [0, 1)");
}

void load_config_file(const std::string& path, DaemonConfig& cfg) {
  std::ifstream in(path);
  if (!in) fail("cannot open '" + path + "'");
  nlohmann::json j;
  try {
    in >> j;
  } catch (const nlohmann::json::exception& e) {
    fail("'" + path + "' is not valid JSON (" + e.what() + ")");
  }
  if (!j.is_object()) fail("'" + path + "' must hold a JSON object");
  static const char* const kKeys[] = {
      "model", "task", "urdf", "lcm_url", "channel_pose", "channel_target", "channel_belief",
      "channel_status", "rate_hz", "status_rate_hz", "max_pose_age_s", "max_future_s",
      "predict_after_s", "lost_after_s", "run_for_s", "policy", "accel_limit", "limit_margin",
      "workspace_min", "workspace_max", "rest", "realtime", "priority", "publish", "filter_threads",
      "spin_us", "correction_decay"};
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool known = false;
    for (const char* k : kKeys) known = known || it.key() == k;
    if (!known) fail("'" + path + "': unknown setting '" + it.key() + "'");
  }
  DaemonConfig c = cfg;  // all or nothing: cfg changes only when the whole file is good
  read(j, "model", c.model, path);
  read(j, "task", c.task, path);
  read(j, "urdf", c.urdf, path);
  read(j, "lcm_url", c.lcm_url, path);
  read(j, "channel_pose", c.channel_pose, path);
  read(j, "channel_target", c.channel_target, path);
  read(j, "channel_belief", c.channel_belief, path);
  read(j, "channel_status", c.channel_status, path);
  read(j, "rate_hz", c.rate_hz, path);
  read(j, "status_rate_hz", c.status_rate_hz, path);
  read(j, "max_pose_age_s", c.max_pose_age_s, path);
  read(j, "max_future_s", c.max_future_s, path);
  read(j, "predict_after_s", c.tracking.predict_after_s, path);
  read(j, "lost_after_s", c.tracking.lost_after_s, path);
  read(j, "run_for_s", c.run_for_s, path);
  std::string policy = c.policy == LimitPolicy::clamp ? "clamp" : "hold";
  read(j, "policy", policy, path);
  if (policy == "clamp")
    c.policy = LimitPolicy::clamp;
  else if (policy == "hold")
    c.policy = LimitPolicy::hold;
  else
    fail("'" + path + "': 'policy' must be \"clamp\" or \"hold\", not \"" + policy + "\"");
  std::string publish = c.publish == runtime::PublishMode::on_pose ? "pose" : "tick";
  read(j, "publish", publish, path);
  if (publish == "pose")
    c.publish = runtime::PublishMode::on_pose;
  else if (publish == "tick")
    c.publish = runtime::PublishMode::tick;
  else
    fail("'" + path + "': 'publish' must be \"pose\" or \"tick\", not \"" + publish + "\"");
  read(j, "accel_limit", c.accel_limit, path);
  read(j, "limit_margin", c.limit_margin, path);
  read(j, "workspace_min", c.workspace_min, path);
  read(j, "workspace_max", c.workspace_max, path);
  read(j, "rest", c.rest, path);
  read(j, "realtime", c.realtime, path);
  read(j, "priority", c.priority, path);
  read(j, "filter_threads", c.filter_threads, path);
  read(j, "spin_us", c.spin_us, path);
  read(j, "correction_decay", c.correction_decay, path);
  c.validate();
  cfg = c;
}

}  // namespace tandem::transport
