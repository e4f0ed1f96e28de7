// tandemd: the real-time daemon. Human poses in over LCM, validated YuMi joint targets out.
// A thin front end: settings from an optional JSON file, then flags on top, then
// tandem::transport::Daemon. Exit codes: 0 clean stop, 1 runtime failure, 2 bad usage/config.
// The flags are made from the settings table (tandem/transport/daemon_settings.hpp): one flag
// per setting, "--" + its JSON key with '-' for '_'.
#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <exception>
#include <string>
#include <type_traits>
#include <vector>

#include "tandem/core/error.hpp"
#include "tandem/transport/daemon.hpp"
#include "tandem/transport/daemon_settings.hpp"

namespace {
std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }
}  // namespace

int main(int argc, char** argv) {
  using namespace tandem::transport;
  CLI::App app{"tandemd " TANDEM_VERSION ": human poses in over LCM, validated YuMi joint targets out"};
  std::string config_file;
  bool print_settings = false;
  app.add_option("--config", config_file, "JSON file of settings (flags given here override it)");
  app.add_flag("--print-settings-markdown", print_settings, "print the settings table (docs/daemon.md) and exit");
  // Flags are parsed into a separate copy and applied over the file, so a flag always wins.
  const std::vector<DaemonSetting>& settings = daemon_settings();
  const DaemonConfig defaults;
  DaemonConfig f;
  std::vector<std::string> choice_text(settings.size());  // an enumerated setting's flag, as text
  std::vector<CLI::Option*> option(settings.size()), old_option(settings.size(), nullptr);
  for (std::size_t i = 0; i < settings.size(); ++i) {
    const DaemonSetting& s = settings[i];
    const std::string help = std::string(s.help) + " (default " + s.value_text(defaults) + ")";
    auto add = [&](const std::string& name, const std::string& text) {
      return std::visit(
          [&](const auto& a) -> CLI::Option* {
            using A = std::decay_t<decltype(a)>;
            if constexpr (std::is_same_v<A, SettingChoice>) {
              return app.add_option(name, choice_text[i], text)
                  ->check(CLI::IsMember(std::vector<std::string>(a.names.begin(), a.names.end())));
            } else {
              return app.add_option(name, a.ref(f), text);  // a std::array takes its size in values
            }
          },
          s.access);
    };
    option[i] = add(s.flag(), help);
    if (s.old_flag) old_option[i] = add(s.old_flag, "")->group("");  // hidden: an older name
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (print_settings) {
    std::fputs(daemon_settings_markdown().c_str(), stdout);
    return 0;
  }

  DaemonConfig cfg;
  try {
    if (!config_file.empty()) load_config_file(config_file, cfg);
    // Apply every flag that was given on the command line.
    for (std::size_t i = 0; i < settings.size(); ++i) {
      const DaemonSetting& s = settings[i];
      const bool old = old_option[i] && old_option[i]->count() > 0;
      if (option[i]->count() == 0 && !old) continue;
      if (old) std::fprintf(stderr, "tandemd: %s is an old name of %s\n", s.old_flag, s.flag().c_str());
      if (const auto* c = std::get_if<SettingChoice>(&s.access))
        for (std::size_t k = 0; k < c->names.size(); ++k)
          if (choice_text[i] == c->names[k]) c->set(f, k);
      s.copy(f, cfg);
    }
    if (const std::string why = cfg.validate(); !why.empty()) throw tandem::Error("settings: " + why);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tandemd: %s\n", e.what());
    return 2;
  }

  try {
    Daemon daemon(cfg);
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
