// The daemon's building blocks: the lock-free latest-value hand-off (single-threaded semantics
// and a two-thread torture test that every value taken is whole and the sequence never goes
// back), the loop timing statistics against a sorted reference, the dropout state machine, and
// the config file's checks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <atomic>
#include <cstdint>
#include <random>
#include <thread>
#include <vector>

#include "tandem/core/error.hpp"
#include "tandem/transport/daemon_config.hpp"
#include "tandem/transport/latency_histogram.hpp"
#include "tandem/transport/latest_box.hpp"
#include "tandem/transport/loop_stats.hpp"
#include "tandem/transport/spsc_ring.hpp"
#include "tandem/transport/tracking_state.hpp"
#include "test_util.hpp"

using namespace tandem::transport;

namespace {
struct Sample {
  std::int64_t seq;
  double payload[15];  // every entry equals seq: a torn read would show as a mismatch
};
Sample make_sample(std::int64_t s) {
  Sample x{};
  x.seq = s;
  for (double& p : x.payload) p = static_cast<double>(s);
  return x;
}
}  // namespace

TEST(LatestBox, TakesOnlyNewValuesAndTheNewestOne) {
  LatestBox<Sample> box;
  Sample out = make_sample(-1);
  EXPECT_FALSE(box.take(out));
  EXPECT_EQ(out.seq, -1);
  box.put(make_sample(1));
  box.put(make_sample(2));
  box.put(make_sample(3));
  ASSERT_TRUE(box.take(out));
  EXPECT_EQ(out.seq, 3);  // the older two were overwritten, never seen
  EXPECT_FALSE(box.take(out));
  EXPECT_EQ(out.seq, 3);
  box.put(make_sample(4));
  ASSERT_TRUE(box.take(out));
  EXPECT_EQ(out.seq, 4);
  EXPECT_EQ(box.puts(), 4u);
}

TEST(LatestBox, TwoThreadsNeverTearAValueNorGoBack) {
  LatestBox<Sample> box;
  const std::int64_t kPuts = 200000;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (std::int64_t s = 0; s < kPuts; ++s) box.put(make_sample(s));
    done.store(true);
  });
  std::int64_t last = -1, taken = 0, torn = 0, backwards = 0;
  Sample out{};
  for (;;) {
    const bool finished = done.load();  // read before the take: a later put is still seen
    if (box.take(out)) {
      ++taken;
      for (double p : out.payload) torn += p != static_cast<double>(out.seq);
      backwards += out.seq <= last;
      last = out.seq;
    } else if (finished) {
      break;
    }
  }
  writer.join();
  EXPECT_EQ(torn, 0);
  EXPECT_EQ(backwards, 0);
  EXPECT_GT(taken, 0);
  EXPECT_EQ(last, kPuts - 1);  // the newest value is never lost
}

TEST(LoopStats, PercentilesMatchASortedReference) {
  std::mt19937_64 rng(3);
  std::exponential_distribution<double> d(0.01);
  LoopStats stats(1000);
  std::vector<double> all;
  for (int i = 0; i < 2500; ++i) {
    const double v = d(rng);
    stats.add(v);
    all.push_back(v);
  }
  // The window holds the last 1000 samples.
  std::vector<double> last(all.end() - 1000, all.end());
  std::sort(last.begin(), last.end());
  const TimingSummary s = stats.summarise(true);
  EXPECT_EQ(s.count, 1000u);
  EXPECT_EQ(s.p50, last[499]);  // nearest rank: ceil(0.5·1000) = 500th
  EXPECT_EQ(s.p99, last[989]);
  EXPECT_EQ(s.max, last.back());
  EXPECT_EQ(stats.summarise(false).count, 0u);  // reset
}

// The whole-run histogram: its quantiles are the sorted reference's rounded up to the 1 µs bin
// edge (exact beyond the ceiling, where only the max is kept); negative samples count as 0.
TEST(LatencyHistogram, QuantilesAreTheSortedReferenceToOneMicrosecond) {
  std::mt19937_64 rng(4);
  std::lognormal_distribution<double> d(std::log(400.0), 0.6);  // µs, a long tail past 2 ms
  LatencyHistogram h(2000);
  std::vector<double> all;
  for (int i = 0; i < 20000; ++i) {
    const double v = d(rng);
    h.add(v);
    all.push_back(v);
  }
  h.add(-5.0);
  all.push_back(0.0);
  std::sort(all.begin(), all.end());
  EXPECT_EQ(h.count(), 20001);
  EXPECT_EQ(h.max(), all.back());
  for (const double q : {0.01, 0.5, 0.9, 0.99}) {
    const double ref = all[static_cast<std::size_t>(std::ceil(q * 20001.0)) - 1];
    ASSERT_LT(ref, 2000.0);
    EXPECT_EQ(h.quantile(q), std::floor(ref) + 1.0) << "q " << q;
  }
  // The top quantiles fall beyond the ceiling: the max itself.
  EXPECT_GT(all[19990], 2000.0);
  EXPECT_EQ(h.quantile(0.9999), all.back());
  EXPECT_EQ(LatencyHistogram().quantile(0.5), 0.0);
}

TEST(TrackingState, WaitingTrackingPredictOnlyLostAndBack) {
  TrackingPolicy p;
  p.predict_after_s = 0.05;
  p.lost_after_s = 0.5;
  TrackingState t(p);
  EXPECT_EQ(t.update(0.0, false), Mode::waiting);
  EXPECT_EQ(t.update(1.0, true), Mode::tracking);
  EXPECT_EQ(t.update(1.04, false), Mode::tracking);
  EXPECT_EQ(t.update(1.06, false), Mode::predict_only);
  EXPECT_EQ(t.update(1.49, false), Mode::predict_only);
  EXPECT_EQ(t.update(1.51, false), Mode::human_lost);
  EXPECT_EQ(t.update(3.0, true), Mode::tracking);  // resumes at once when poses return
  t.reset();
  EXPECT_EQ(t.update(3.1, false), Mode::waiting);
}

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

TEST(SpscRing, KeepsOrderRefusesWhenFullAndCrossesThreadsIntact) {
  SpscRing<Sample> ring(4);
  Sample out{};
  EXPECT_FALSE(ring.pop(out));
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(ring.push(make_sample(i)));
  EXPECT_FALSE(ring.push(make_sample(99)));  // full: refused, not overwritten
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(ring.pop(out));
    EXPECT_EQ(out.seq, i);
  }
  EXPECT_FALSE(ring.pop(out));

  SpscRing<Sample> big(64);
  const std::int64_t kN = 200000;
  std::thread producer([&] {
    for (std::int64_t s = 0; s < kN;)
      if (big.push(make_sample(s))) ++s;
  });
  std::int64_t expect = 0, torn = 0;
  while (expect < kN) {
    if (!big.pop(out)) continue;
    torn += out.seq != expect;
    for (double p : out.payload) torn += p != static_cast<double>(out.seq);
    ++expect;
  }
  producer.join();
  EXPECT_EQ(torn, 0);  // every value, in order, whole
}
