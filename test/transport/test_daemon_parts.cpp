// The daemon's settings: the defaults, the config file's checks (a bad file changes nothing)
// and the publish mode and filter threads read from a file. (The real-time parts the daemon is
// built from are tested in test/runtime/test_runtime_parts.cpp.)
#include <gtest/gtest.h>

#include "tandem/core/error.hpp"
#include "tandem/transport/daemon_config.hpp"
#include "test_util.hpp"

using namespace tandem::transport;
using tandem::runtime::PublishMode;

TEST(DaemonConfig, DefaultsNeedOnlyAModelAndAreValid) {
  DaemonConfig c;
  EXPECT_EQ(c.validate(), "model: must be given (required)");
  c.model = "m.json";
  EXPECT_EQ(c.validate(), "");
  EXPECT_EQ(c.lcm_url, "udpm://239.255.76.67:7667?ttl=0");  // never leaves the host
}

TEST(DaemonConfig, FileSettingsApplyAndBadFilesChangeNothing) {
  tandem::test::TempFile good("tandemd_good.json", R"({"model": "x.json", "rate_hz": 500, "policy": "hold",
      "predict_after_s": 0.1, "lost_after_s": 1.0, "workspace_min": [0, -1, 0]})");
  DaemonConfig c;
  load_config_file(good.path(), c);
  EXPECT_EQ(c.model, "x.json");
  EXPECT_EQ(c.rate_hz, 500.0);
  EXPECT_EQ(c.policy, LimitPolicy::hold);
  EXPECT_EQ(c.tracking.lost_after_s, 1.0);
  EXPECT_EQ(c.workspace_min[1], -1.0);

  // Each bad file, and the end of its message: "<file>: tandemd config: <key>: <reason>".
  const std::pair<const char*, const char*> bad[] = {
      {R"({"model": "y.json", "rate_hz": -1})", "rate_hz: must be in (0, 5000]"},
      {R"({"model": "y.json", "rate_hz": "fast"})", "rate_hz: expected a number, got string"},
      {R"({"model": "y.json", "ratehz": 100})", "ratehz: unknown field"},  // a typo
      {R"({"model": "y.json", "policy": "ignore"})", "policy: must be \"clamp\" or \"hold\", got \"ignore\""},
      {R"({"model": "y.json", "publish": "sometimes"})", "publish: must be \"pose\" or \"tick\", got \"sometimes\""},
      {R"({"model": "y.json", "filter_threads": 3})", "filter_threads: must be 1 or 2"},
      {R"({"model": "y.json", "filter_threads": 2.0})", "filter_threads: expected an integer, got number"},
      {R"({"model": "y.json", "priority": 4294967376})", "priority: must be in [-2147483648, 2147483647]"},  // not 80
      {R"({"model": "y.json", "spin_us": 5000})", "spin_us: must be in [0, 1000]"},
      {R"({"model": "y.json", "spin_us": -1})", "spin_us: must be in [0, 1000]"},
      {R"({"model": "y.json", "correction_decay": 1.0})", "correction_decay: must be in [0, 1)"},
      {R"({"model": "y.json", "correction_decay": -0.5})", "correction_decay: must be in [0, 1)"},
      {R"({"model": "y.json", "lost_after_s": 0.01})", "lost_after_s: must be > predict_after_s"},
      {R"({"model": "y.json", "rest": [0, 1]})", "rest: has 2 entries, expected 14"},
      {R"({"model": "y.json", "workspace_max": [1, 1, 1, 1]})", "workspace_max: has 4 entries, expected 3"},
      {R"({"model": "y.json", "workspace_min": [0, 0, 2]})", "workspace_min: must be below workspace_max on every axis"},
      {R"({"model": "y.json", "realtime": 1})", "realtime: expected true or false, got number"},
      {R"({"model": "", "task": "auto"})", "model: must be given (required)"},
      {R"({"model": "y.json", "channel_pose": ""})", "channel_pose: must be a non-empty name"},
      {R"({"model": "y.json")", "not valid JSON (truncated or damaged?)"},
      {R"({"model": "y.json", "rate_hz": 1e999})", "not valid JSON (truncated or damaged?)"},
      {R"([1, 2])", "(top level): expected an object of settings, got array"},
  };
  for (const auto& [text, reason] : bad) {
    tandem::test::TempFile f("tandemd_bad.json", text);
    const DaemonConfig before = c;
    try {
      load_config_file(f.path(), c);
      ADD_FAILURE() << "loaded: " << text;
    } catch (const tandem::Error& e) {
      const std::string m = e.what();
      EXPECT_EQ(m.rfind(f.path() + ": tandemd config: ", 0), 0u) << m;
      EXPECT_NE(m.find(reason), std::string::npos) << text << " -> " << m;
    }
    EXPECT_EQ(c.model, before.model) << text;
    EXPECT_EQ(c.rate_hz, before.rate_hz) << text;
  }
  EXPECT_THROW(load_config_file("/nonexistent/tandemd.json", c), tandem::Error);
}

TEST(DaemonConfig, PublishModeAndFilterThreadsFromAFile) {
  tandem::test::TempFile f("tandemd_publish.json",
                           R"({"model": "x.json", "publish": "tick", "filter_threads": 2, "spin_us": 150})");
  DaemonConfig c;
  EXPECT_EQ(c.publish, PublishMode::on_pose);  // the default
  EXPECT_EQ(c.filter_threads, 1);
  EXPECT_EQ(c.spin_us, 0);
  load_config_file(f.path(), c);
  EXPECT_EQ(c.publish, PublishMode::tick);
  EXPECT_EQ(c.filter_threads, 2);
  EXPECT_EQ(c.spin_us, 150);
}
