#pragma once
// The innovation gate's settings as command-line flags of `tandem predict` and `tandem evaluate`,
// made from tandemd's settings table (tandem/transport/daemon_settings.hpp): the same flag
// (`gate_false_alarm` → --gate-false-alarm), help line, default and range as tandemd's, so an
// offline run is told the daemon's gate in the daemon's words and the two cannot drift apart.
#include <CLI/CLI.hpp>
#include <initializer_list>
#include <string>
#include <variant>

#include "tandem/core/error.hpp"
#include "tandem/transport/daemon_settings.hpp"

namespace tandem::cli {

/// Registers, for each of `keys` (gate settings of type double in tandemd's table), its flag on
/// `c`, writing into that field of `into` (whose values are the defaults shown), checked by the
/// table's rule. @throws tandem::Error on a key that is not a double setting (a programming
/// error of the caller).
inline void add_gate_flags(CLI::App* c, transport::DaemonConfig& into, std::initializer_list<const char*> keys) {
  for (const char* key : keys) {
    const transport::DaemonSetting* s = transport::find_daemon_setting(key);
    const auto* field = s ? std::get_if<transport::SettingField<double>>(&s->access) : nullptr;
    if (!field) throw Error(std::string("gate flags: no setting of type double named ") + key);
    // The value is checked as tandemd checks it: the table's DaemonSetting::check on a copy of
    // the settings holding it.
    c->add_option(s->flag(), field->ref(into), std::string(s->help) + " (as tandemd's " + key + ")")
        ->capture_default_str()
        ->check(CLI::Validator(
            [s, field, &into](std::string& text) -> std::string {
              transport::DaemonConfig trial = into;
              if (!CLI::detail::lexical_cast(text, field->ref(trial)) || !s->check(trial).empty())
                return std::string("must be ") + s->rule;
              return std::string();
            },
            s->rule));
  }
}

}  // namespace tandem::cli
