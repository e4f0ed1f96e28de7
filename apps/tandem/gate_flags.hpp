#pragma once
// The innovation gate's settings as command-line flags of `tandem predict` and `tandem evaluate`,
// made from tandemd's settings table (tandem/transport/daemon_settings.hpp): the same flag
// (`gate_false_alarm` → --gate-false-alarm), help line, default and range as tandemd's, so an
// offline run is told the daemon's gate in the daemon's words and the two cannot drift apart.
#include <CLI/CLI.hpp>
#include <cmath>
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
    const transport::SettingField<double> f = *field;
    const std::string rule = s->rule, name = s->flag();
    c->add_option(name, f.ref(into), std::string(s->help) + " (as tandemd's " + key + ")")
        ->capture_default_str()
        ->check(CLI::Validator(
            [f, rule, &into](std::string& text) -> std::string {
              double v = 0.0;
              if (!CLI::detail::lexical_cast(text, v) || !(f.ok ? f.ok(v, into) : std::isfinite(v)))
                return "must be " + rule;
              return std::string();
            },
            rule));
  }
}

}  // namespace tandem::cli
