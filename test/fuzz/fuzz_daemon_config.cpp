// libFuzzer target: transport::load_config_file (tandemd's JSON config) on arbitrary bytes.
// Properties: no crash; a rejection is a tandem::Error and leaves the config untouched (all or
// nothing); an accepted config passes validate().
#include "fuzz_util.hpp"
#include "tandem/core/error.hpp"
#include "tandem/transport/daemon_config.hpp"
#include "tandem/transport/daemon_settings.hpp"

namespace {
// Every setting (the settings table, daemon_settings.hpp) has the same value.
bool same(const tandem::transport::DaemonConfig& a, const tandem::transport::DaemonConfig& b) {
  for (const tandem::transport::DaemonSetting& s : tandem::transport::daemon_settings())
    if (s.value_text(a) != s.value_text(b)) return false;
  return true;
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
  TANDEM_FUZZ_CHECK(cfg.validate().empty());  // load_config_file only accepts valid settings
  return 0;
}
