// The daemon's loop allocates nothing after start-up: 10⁴ cycles of ControlLoop::cycle through
// every mode (waiting, tracking, predict-only, human lost, tracking again), with the pose
// hand-off (SPSC ring in, ring out) as the daemon's loop thread uses it, counted by the
// replaced allocation functions (test/alloc_counter.hpp). The same for the daemon's wake-up
// path (LoopDriver: drain, publish clock, ingest, emit) at 1 kHz, 10 kHz and through a dropout.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "alloc_counter.hpp"
#include "tandem/runtime/loop_driver.hpp"
#include "tandem/runtime/preview_planner.hpp"
#include "tandem/runtime/spsc_ring.hpp"
#include "runtime/loop_fixture.hpp"

using namespace tandem;
using namespace tandem::runtime;

TEST(NoAllocation, ControlLoopTenThousandCyclesThroughEveryMode) {
  const model::Bundle b = test::loop_bundle();
  const validate::Validator v = test::loop_validator();
  ControlLoopOptions o = test::loop_options();
  o.tracking.predict_after_s = 0.02;
  o.tracking.lost_after_s = 0.1;
  o.correction_decay = 0.5;  // the command smoother's path too (--correction-decay)
  ControlLoop loop(b, 0, v, o);
  SpscRing<PoseSample> in(64);
  SpscRing<TargetSample> out_ring(64);
  const Eigen::MatrixXd obs = test::loop_observations(500);
  std::vector<PoseSample> batch(16);
  TargetSample out, sink;
  int modes_seen[4] = {0, 0, 0, 0};
  std::size_t allocs = 0;
  {
    test::CountScope count;
    for (int c = 0; c < 10000; ++c) {
      const int phase = c % 500;  // 0–49 waiting/tracking, then a gap, then poses again
      const bool send = c >= 10 && (phase < 300 || phase > 400);
      if (send) in.push(test::pose_at(obs, phase));
      int n = 0;
      while (n < 16 && in.pop(batch[static_cast<std::size_t>(n)])) ++n;
      loop.cycle(0.004 * c, batch.data(), n, out);
      out_ring.push(out);
      if (c % 2 == 0) loop.prepare();  // the prediction ahead (the daemon: after every target)
      out_ring.pop(sink);
      ++modes_seen[static_cast<int>(loop.mode())];
    }
    allocs = count.count();
  }
  EXPECT_EQ(allocs, 0u);
  for (int m = 0; m < 4; ++m) EXPECT_GT(modes_seen[m], 0) << "mode " << m << " not exercised";
  EXPECT_GT(loop.counters().prepared_steps, 0);
  EXPECT_LT(loop.counters().prepared_steps, loop.counters().filter_steps);  // both kinds of step
}

// The look-ahead preview (tandemd --preview-points) beside the loop: 5 000 cycles through
// tracking, predict-only and lost, a preview of 250 points due every 25 cycles.
TEST(NoAllocation, PreviewPlannerFiveThousandCycles) {
  const model::Bundle b = test::loop_bundle(0.02);
  const validate::Validator v = test::loop_validator();
  ControlLoopOptions o = test::loop_options();
  o.tracking.predict_after_s = 0.02;
  o.tracking.lost_after_s = 0.1;
  ControlLoop loop(b, 0, v, o);
  PreviewPlanner pp(b, v, 0.004, PreviewOptions{kMaxPreviewPoints, 10.0});
  auto pv = std::make_unique<PreviewSample>();
  const Eigen::MatrixXd obs = test::loop_observations(500);
  TargetSample out;
  std::size_t allocs = 0;
  {
    test::CountScope count;
    for (int c = 0; c < 5000; ++c) {
      const int phase = c % 500;
      const PoseSample p = test::pose_at(obs, phase);
      loop.cycle(0.004 * c, &p, phase < 300 || phase > 400 ? 1 : 0, out);
      loop.prepare();
      pp.tick(0.004 * c, loop, out, *pv);
    }
    allocs = count.count();
  }
  EXPECT_EQ(allocs, 0u);
  EXPECT_GE(pp.made(), 50);  // about 9 per 500 cycles (tracking and predict-only only)
}

TEST(NoAllocation, LoopDriverTenThousandWakeUpsAtEveryPoseRate) {
  const model::Bundle b = test::loop_bundle();
  const validate::Validator v = test::loop_validator();
  ControlLoopOptions o = test::loop_options();
  o.tracking.predict_after_s = 0.02;
  o.tracking.lost_after_s = 0.1;
  ControlLoop loop(b, 0, v, o);
  LoopDriver d(loop, PublishClockOptions{});
  SpscRing<PoseSample> in(1024);
  const Eigen::MatrixXd obs = test::loop_observations(500);
  TargetSample out;
  std::size_t allocs = 0;
  int wakes = 0, published = 0;
  {
    test::CountScope count;
    d.start(0.0);
    double next_pose = 0.001;
    int k = 0;
    while (wakes < 10000) {
      const double t = std::min(d.next_wake(), next_pose);
      // 0–1 s: 1 kHz; 1–1.3 s: 10 kHz; 1.3–1.6 s: nothing (predict-only, human lost); again 1 kHz.
      const double phase = std::fmod(t, 2.0);
      if (t >= next_pose) {
        if (phase < 1.3 || phase > 1.6) {
          PoseSample p = test::pose_at(obs, k % 500);
          p.seq = k++;
          p.recv_s = t;
          p.utime = std::llround(1e6 * t);
          in.push(p);
        }
        next_pose += (phase >= 1.0 && phase < 1.3) ? 0.0001 : 0.001;
      }
      if (d.wake(t, in, out)) {
        ++published;
        loop.prepare();
      }
      ++wakes;
    }
    allocs = count.count();
  }
  EXPECT_EQ(allocs, 0u);
  EXPECT_GT(published, 500);
  EXPECT_GT(d.counters().superseded, 1000);
  EXPECT_GT(loop.counters().predict_steps, 0);
  EXPECT_GT(loop.counters().targets_held, 0);
  EXPECT_GT(loop.counters().prepared_steps, 0);
}

TEST(NoAllocation, LoopCounterSeesAnAllocation) {
  std::size_t allocs = 0;
  {
    test::CountScope count;
    test::alloc_sink = new double[3];
    allocs = count.count();
  }
  delete[] static_cast<double*>(test::alloc_sink);
  EXPECT_GE(allocs, 1u);
}

// ---- task switching (tandemd --task auto): recognise, switch, replay, track, lose the person,
// restart for the next one, all without allocating ----------------------------------------------
#include "model/model_fixture.hpp"
#include "recognise/handover_recognizer_fixture.hpp"
#include "tandem/recognise/bundle_recognizer.hpp"
#include "tandem/recognise/model_file.hpp"
#include "tandem/runtime/task_switch.hpp"

TEST(NoAllocation, TaskSwitchingLoopThroughDecisionReplayAndNewPeople) {
  const model::Bundle b = test::small_bundle();
  const io::Manifest m = io::load_manifest(test::synthetic_manifest());
  // The recognizer as the daemon has it, read back from the model file's JSON.
  const recognise::ModelFile file = recognise::model_from_json(
      recognise::model_to_json({b, recognise::train_recognizer(m, b, test::handover_recognizer_options())}));
  ASSERT_TRUE(file.recognizer);
  const recognise::TaskRecognizer& rec = *file.recognizer;
  const validate::Validator v = test::loop_validator();
  ControlLoopOptions o = test::loop_options();
  o.tracking.predict_after_s = 0.2;
  o.tracking.lost_after_s = 0.5;
  TaskSwitchingLoop loop(b, kAutoTask, &rec, v, o);
  // Person 1 does handover_mid, person 2 handover_low, person 3 stands still; 1 s apart.
  const Eigen::MatrixXd people[3] = {io::load_task(m, 0).human[2].position,
                                     io::load_task(m, 1).human[5].position,
                                     io::load_task(m, 0).human[0].position.row(0).replicate(40, 1)};
  TargetSample out;
  TaskBelief belief;
  int decided[3] = {-2, -2, -2};
  std::int64_t seq = 0;
  std::size_t allocs = 0;
  {
    test::CountScope count;
    long c = 0;
    for (int p = 0; p < 3; ++p) {
      const Eigen::MatrixXd& obs = people[p];
      for (int k = 0; k < obs.rows(); ++k) {
        for (int r = 0; r < 12; ++r, ++c) {  // one pose per 48 ms
          PoseSample s = test::pose_at(obs, k);
          s.seq = seq;
          s.utime = 1000 + 4000 * c;  // measured as it arrives
          loop.cycle(0.004 * static_cast<double>(c), &s, r == 0 ? 1 : 0, out);
          loop.prepare();
          seq += r == 0;
          loop.belief(belief);
        }
      }
      decided[p] = loop.task();
      for (int r = 0; r < 250; ++r, ++c) {
        loop.cycle(0.004 * static_cast<double>(c), nullptr, 0, out);
        loop.prepare();
      }
    }
    allocs = count.count();
  }
  EXPECT_EQ(allocs, 0u);
  EXPECT_EQ(decided[0], 0);
  EXPECT_EQ(decided[1], 1);
  EXPECT_EQ(decided[2], -1);
  EXPECT_EQ(loop.switch_counters().persons, 3);
  EXPECT_GT(loop.switch_counters().replayed_poses, 0);
  EXPECT_GT(loop.counters().prepared_steps, 0);
}
