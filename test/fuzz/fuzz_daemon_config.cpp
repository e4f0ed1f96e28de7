// libFuzzer target: transport::load_config_file (tandemd's JSON config) on arbitrary bytes.
// Properties: no crash; a rejection is a tandem::Error and leaves the config untouched (all or
// nothing); an accepted config passes validate().
#include "fuzz_util.hpp"
#include "tandem/core/error.hpp"
#include "tandem/transport/daemon_config.hpp"

namespace {
bool same(const tandem::transport::DaemonConfig& a, const tandem::transport::DaemonConfig& b) {
  return a.model == b.model && a.task == b.task && a.urdf == b.urdf && a.lcm_url == b.lcm_url &&
         a.channel_pose == b.channel_pose && a.channel_target == b.channel_target &&
         a.channel_belief == b.channel_belief && a.channel_status == b.channel_status &&
         a.rate_hz == b.rate_hz && a.publish == b.publish && a.status_rate_hz == b.status_rate_hz &&
         a.max_pose_age_s == b.max_pose_age_s && a.max_future_s == b.max_future_s &&
         a.tracking.predict_after_s == b.tracking.predict_after_s &&
         a.tracking.lost_after_s == b.tracking.lost_after_s && a.run_for_s == b.run_for_s &&
         a.policy == b.policy && a.accel_limit == b.accel_limit && a.limit_margin == b.limit_margin &&
         a.workspace_min == b.workspace_min && a.workspace_max == b.workspace_max && a.rest == b.rest &&
         a.realtime == b.realtime && a.priority == b.priority && a.filter_threads == b.filter_threads &&
         a.correction_decay == b.correction_decay;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  tandem::fuzz::MemFile file(data, size);
  tandem::transport::DaemonConfig cfg;
  cfg.model = "preset.json";  // a valid starting point, as after the defaults
  const tandem::transport::DaemonConfig before = cfg;
  try {
    tandem::transport::load_config_file(file.path(), cfg);
  } catch (const tandem::Error&) {
    TANDEM_FUZZ_CHECK(same(cfg, before));
    return 0;
  }
  cfg.validate();  // must not throw: load_config_file only accepts valid settings
  return 0;
}
