#include "tandem/transport/daemon_config.hpp"

#include <climits>
#include <nlohmann/json.hpp>
#include <type_traits>

#include "tandem/core/error.hpp"
#include "tandem/core/json_reader.hpp"
#include "tandem/transport/daemon_settings.hpp"

namespace tandem::transport {
namespace {

// Reads the value of setting `s` at `r` into `c` (the type is the field's: no conversion).
void read_setting(const DaemonSetting& s, const JsonReader& r, DaemonConfig& c) {
  std::visit(
      [&](const auto& a) {
        using A = std::decay_t<decltype(a)>;
        if constexpr (std::is_same_v<A, SettingChoice>) {
          a.set(c, r.choice(a.names));
        } else {
          auto& v = a.ref(c);
          using T = std::decay_t<decltype(v)>;
          if constexpr (std::is_same_v<T, std::string>) v = r.string();
          else if constexpr (std::is_same_v<T, bool>) v = r.boolean();
          else if constexpr (std::is_same_v<T, int>) v = static_cast<int>(r.integer(INT_MIN, INT_MAX));
          else if constexpr (std::is_same_v<T, double>) v = r.number();
          else {  // std::array<double, N>
            const Eigen::VectorXd x = r.numbers(static_cast<Eigen::Index>(v.size()));
            for (std::size_t i = 0; i < v.size(); ++i) v[i] = x(static_cast<Eigen::Index>(i));
          }
        }
      },
      s.access);
}

}  // namespace

std::string DaemonConfig::validate() const {
  for (const DaemonSetting& s : daemon_settings())
    if (const std::string why = s.check(*this); !why.empty()) return s.key + (": " + why);
  return "";
}

void load_config_file(const std::string& path, DaemonConfig& cfg) {
  const nlohmann::json j = read_json_file(path, "tandemd config");
  const JsonReader r(j, "tandemd config", path);
  if (!j.is_object()) r.fail(std::string("expected an object of settings, got ") + j.type_name());
  DaemonConfig c = cfg;  // all or nothing: cfg changes only when the whole file is good
  for (auto it = j.begin(); it != j.end(); ++it) {
    const DaemonSetting* s = find_daemon_setting(it.key());
    if (!s) r.fail_field(it.key(), "unknown field (the settings: docs/daemon.md)");
    read_setting(*s, r[it.key().c_str()], c);
  }
  for (const DaemonSetting& s : daemon_settings())
    if (const std::string why = s.check(c); !why.empty()) r.fail_field(s.key, why);
  cfg = c;
}

}  // namespace tandem::transport
