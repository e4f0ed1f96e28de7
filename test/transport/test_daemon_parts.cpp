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
  EXPECT_THROW(c.validate(), tandem::Error);
  c.model = "m.json";
  EXPECT_NO_THROW(c.validate());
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

  const char* bad[] = {
      R"({"model": "y.json", "rate_hz": -1})",                 // out of range
      R"({"model": "y.json", "rate_hz": "fast"})",             // wrong type
      R"({"model": "y.json", "ratehz": 100})",                 // unknown key (a typo)
      R"({"model": "y.json", "policy": "ignore"})",            // bad enum
      R"({"model": "y.json", "publish": "sometimes"})",        // bad enum
      R"({"model": "y.json", "filter_threads": 3})",           // out of range
      R"({"model": "y.json", "spin_us": 5000})",               // out of range
      R"({"model": "y.json", "spin_us": -1})",                 // out of range
      R"({"model": "y.json", "correction_decay": 1.0})",       // out of range: [0, 1)
      R"({"model": "y.json", "correction_decay": -0.5})",      // out of range
      R"({"model": "y.json", "lost_after_s": 0.01})",          // below predict_after_s
      R"({"model": "y.json", "rest": [0, 1]})",                // wrong length
      R"({"model": "y.json")",                                  // truncated JSON
      R"([1, 2])",                                              // not an object
  };
  for (const char* text : bad) {
    tandem::test::TempFile f("tandemd_bad.json", text);
    const DaemonConfig before = c;
    EXPECT_THROW(load_config_file(f.path(), c), tandem::Error) << text;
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
