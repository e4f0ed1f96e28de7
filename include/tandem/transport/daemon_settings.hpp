#pragma once
/// @file
/// tandemd's settings as one table: every field of DaemonConfig once, with its key, its help
/// line, how to reach it and what values it may take. The table drives everything that names
/// the settings, so they cannot drift apart:
///   - the JSON config file's keys (load_config_file: unknown keys, wrong types and values out
///     of range are refused);
///   - the command-line flags of apps/tandemd: flag = "--" + key with '-' for '_'
///     (`rate_hz` → `--rate-hz`), applied over the file;
///   - DaemonConfig::validate(): each entry's rule, in table order;
///   - the settings table of docs/daemon.md (daemon_settings_markdown(), printed by
///     `tandemd --print-settings-markdown`; a test fails when the doc differs from it).
/// A new setting is a field in DaemonConfig and one entry in daemon_settings.cpp.

#include <array>
#include <functional>
#include <string>
#include <variant>
#include <vector>

#include "tandem/transport/daemon_config.hpp"

namespace tandem::transport {

/// One setting of type T: a reference to its field in a DaemonConfig, and its rule (nullptr:
/// every value of the type; a number must always be finite).
template <class T>
struct SettingField {
  std::function<T&(DaemonConfig&)> ref;
  std::function<bool(const T&, const DaemonConfig&)> ok;
};

/// An enumerated setting, spelled as one of `names` (in files and on the command line).
struct SettingChoice {
  std::vector<const char*> names;
  std::function<std::size_t(const DaemonConfig&)> get;  ///< index into names
  std::function<void(DaemonConfig&, std::size_t)> set;
};

struct DaemonSetting {
  using Access = std::variant<SettingField<std::string>, SettingField<bool>, SettingField<int>, SettingField<double>,
                              SettingField<std::array<double, 3>>, SettingField<std::array<double, 14>>, SettingChoice>;
  const char* key;   ///< the JSON key, e.g. "rate_hz"
  const char* help;  ///< one line: what it does (unit in brackets)
  /// The valid values in words, completing "must be …" (e.g. "in (0, 5000]"); empty when the
  /// type says it all.
  const char* rule;
  Access access;
  /// An older flag still accepted for this setting (hidden from --help), or nullptr.
  const char* old_flag = nullptr;

  /// "--" + key with '-' for '_'.
  std::string flag() const;
  /// The value in `c`, as written in a JSON file: "250", "\"auto\"", "[-0.3, -0.8, -0.05]".
  std::string value_text(const DaemonConfig& c) const;
  /// "" when the value in `c` obeys the rule, else "<key>: must be <rule>".
  std::string check(const DaemonConfig& c) const;
  /// Copies this setting's value from `from` into `to`.
  void copy(const DaemonConfig& from, DaemonConfig& to) const;
};

/// The table, in the order of DaemonConfig's fields (and of docs/daemon.md).
const std::vector<DaemonSetting>& daemon_settings();

/// The entry of `key`, or nullptr.
const DaemonSetting* find_daemon_setting(const std::string& key);

/// docs/daemon.md's settings table (Markdown, one row per setting: key, flag, default, valid
/// values, meaning), ending with a newline.
std::string daemon_settings_markdown();

}  // namespace tandem::transport
