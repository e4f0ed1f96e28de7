// tandemd's settings table (daemon_settings.hpp) drives the config file, the flags, validate()
// and docs/daemon.md: the doc's table is the table's rendering, tandemd prints the same and has
// one flag per setting ("--" + key, '-' for '_'), a file of every setting reads back as written,
// flags are checked by the same rules as the file, and the old --smooth-corrections still works.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "tandem/transport/daemon_config.hpp"
#include "tandem/transport/daemon_settings.hpp"
#include "test_util.hpp"

using namespace tandem::transport;

namespace {

using Outcome = tandem::test::CliResult;

// Runs tandemd with `args` (a shell command line).
Outcome tandemd(const std::string& args, bool merge_stderr = true) {
  return tandem::test::run_program(TANDEM_DAEMON, args, merge_stderr);
}

// The part of docs/daemon.md between the two markers around the settings table.
std::string doc_table() {
  const std::string doc = tandem::test::read_file(tandem::test::data_dir() + "/../docs/daemon.md");
  const std::string begin = "<!-- settings table: tandemd --print-settings-markdown -->\n";
  const std::string end = "<!-- end of settings table -->";
  const auto a = doc.find(begin), b = doc.find(end);
  if (a == std::string::npos || b == std::string::npos || b < a) return "(markers not found in docs/daemon.md)";
  return doc.substr(a + begin.size(), b - a - begin.size());
}

}  // namespace

TEST(DaemonSettings, KeysAndFlagsAreUniqueAndFollowTheKey) {
  std::set<std::string> keys, flags;
  for (const DaemonSetting& s : daemon_settings()) {
    EXPECT_TRUE(keys.insert(s.key).second) << s.key;
    EXPECT_TRUE(flags.insert(s.flag()).second) << s.key;
    std::string k = s.flag().substr(2);
    for (char& c : k)
      if (c == '-') c = '_';
    EXPECT_EQ(k, s.key);
    EXPECT_EQ(find_daemon_setting(s.key), &s);
  }
  EXPECT_EQ(keys.size(), 35u);  // every field of DaemonConfig (tracking counts two)
  EXPECT_EQ(find_daemon_setting("smooth_corrections"), nullptr);
  EXPECT_EQ(find_daemon_setting("correction_decay")->flag(), "--correction-decay");
  EXPECT_STREQ(find_daemon_setting("correction_decay")->old_flag, "--smooth-corrections");
}

// The doc's table is generated: this fails when a setting changes without the doc (rerun
// `tandemd --print-settings-markdown` and paste its output between the markers).
TEST(DaemonSettings, TheDocsTableIsTheTablesRendering) {
  EXPECT_EQ(doc_table(), daemon_settings_markdown());
  const Outcome r = tandemd("--print-settings-markdown", false);
  EXPECT_EQ(r.code, 0);
  EXPECT_EQ(r.output, daemon_settings_markdown());
}

TEST(DaemonSettings, TandemdHasOneFlagPerSettingAndHidesTheOldName) {
  const Outcome r = tandemd("--help");
  EXPECT_EQ(r.code, 0) << r.output;
  for (const DaemonSetting& s : daemon_settings()) EXPECT_NE(r.output.find(s.flag()), std::string::npos) << s.flag();
  EXPECT_EQ(r.output.find("--smooth-corrections"), std::string::npos) << r.output;
}

// Every setting written to a file with a value other than its default reads back as written.
TEST(DaemonSettings, AFileOfEverySettingReadsBackAsWritten) {
  const nlohmann::json j = nlohmann::json::parse(R"({"model": "m.json", "task": "handover_low", "urdf": "y.urdf",
      "lcm_url": "udpm://239.255.76.67:7668?ttl=0", "channel_pose": "P", "channel_target": "T",
      "channel_belief": "B", "channel_status": "S", "rate_hz": 500.0, "publish": "tick", "status_rate_hz": 20.0,
      "max_pose_age_s": 0.3, "max_future_s": 0.01, "predict_after_s": 0.1, "lost_after_s": 1.5,
      "run_for_s": 7.5, "policy": "hold", "accel_limit": 30.0, "limit_margin": 0.02,
      "workspace_min": [-0.2, -0.7, 0.0], "workspace_max": [0.7, 0.7, 0.9],
      "rest": [0.1, -2.2, 2.3, 0.5, 0.0, 0.7, 0.0, 0.0, -2.2, -2.3, 0.5, 0.0, 0.7, 0.1],
      "realtime": false, "priority": 70, "filter_threads": 2, "spin_us": 150, "correction_decay": 0.5,
      "gate_false_alarm": 0.001, "gate_reacquire_s": 0.5, "gate_jump_factor": 3.0, "gate_phase_slip": 0.25, "commander_listen_s": 0.2, "channel_preview": "V",
      "preview_points": 25, "preview_rate_hz": 5.0})");
  ASSERT_EQ(j.size(), daemon_settings().size());
  tandem::test::TempFile f("all.json", j.dump());
  DaemonConfig c;
  load_config_file(f.path(), c);
  const DaemonConfig d;
  for (const DaemonSetting& s : daemon_settings()) {
    ASSERT_TRUE(j.contains(s.key)) << s.key;
    EXPECT_EQ(s.value_text(c), j[s.key].dump()) << s.key;
    EXPECT_NE(s.value_text(c), s.value_text(d)) << s.key << ": the file should change every setting";
    DaemonConfig e;
    s.copy(c, e);
    EXPECT_EQ(s.value_text(e), j[s.key].dump()) << s.key;
  }
  EXPECT_EQ(c.tracking.lost_after_s, 1.5);
  EXPECT_EQ(c.publish, tandem::runtime::PublishMode::tick);
  EXPECT_EQ(c.policy, LimitPolicy::hold);
}

// Flags go through validate() with the file's rules; a flag overrides the file; the old name of
// correction_decay is accepted with a note. A settings error exits 2 before the model is read,
// so a missing model exiting 1 shows the settings were accepted.
TEST(DaemonSettings, FlagsAreCheckedByTheTablesRules) {
  Outcome r = tandemd("--model m.json --correction-decay 1.5");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("tandemd: settings: correction_decay: must be in [0, 1)"), std::string::npos) << r.output;
  r = tandemd("--model m.json --smooth-corrections 1.5");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("correction_decay: must be in [0, 1)"), std::string::npos) << r.output;
  r = tandemd("--model /nonexistent/m.json --smooth-corrections 0.5");
  EXPECT_EQ(r.code, 1) << r.output;
  EXPECT_NE(r.output.find("--smooth-corrections is an old name of --correction-decay"), std::string::npos) << r.output;
  r = tandemd("--correction-decay 0.5");
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("tandemd: settings: model: must be given (required)"), std::string::npos) << r.output;
  r = tandemd("--model m.json --publish sometimes");
  EXPECT_EQ(r.code, 2) << r.output;
  r = tandemd("--model m.json --workspace-min 0 0");
  EXPECT_EQ(r.code, 2) << r.output;
  tandem::test::TempFile f("cfg.json", R"({"model": "/nonexistent/m.json", "rate_hz": 500, "status_rate_hz": 400})");
  r = tandemd("--config " + f.path() + " --rate-hz 300");  // the flag wins, and breaks status_rate_hz
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("tandemd: settings: status_rate_hz: must be in (0, rate_hz]"), std::string::npos) << r.output;
  r = tandemd("--config " + f.path() + " --status-rate-hz 10 --policy hold --publish tick --rest 0 0 0 0 0 0 0 0 0 0 0 0 0 0");
  EXPECT_EQ(r.code, 1) << r.output;  // settings accepted, the model file is missing
  EXPECT_NE(r.output.find("/nonexistent/m.json: model file: cannot open the file"), std::string::npos) << r.output;
}
