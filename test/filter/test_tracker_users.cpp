// One battery for every user of filter::Tracker: the daemon's control loop, `tandem predict`'s
// filter_sequence, the evaluation's FilterPredictor (and its command smoother) and the C API's
// filter handle, each run on the same samples and compared bit for bit with a reference run of
// the tracker itself — so the evaluation measures the code the robot runs. Every user runs the
// daemon's default innovation gate (InnovationGate::for_period of the model's period); the
// samples hold a 1 m glitch at step 5, and this fixture's uncalibrated model gates the later
// poses too (test/runtime/loop_fixture.hpp), so the battery covers accepted and gated steps.
#include <gtest/gtest.h>

#include <cstring>
#include <limits>
#include <vector>

#include "tandem/eval/command_smoother.hpp"
#include "tandem/eval/filter_predictor.hpp"
#include "tandem/filter/correction_smoother.hpp"
#include "tandem/filter/tracker.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "tandem/tandem.h"
#include "model/model_fixture.hpp"
#include "runtime/loop_fixture.hpp"
#include "tandem/io/manifest.hpp"

using namespace tandem;
namespace rt = tandem::runtime;  // the I/O-free real-time core

namespace {

constexpr int kT = 50;
constexpr double kVar = 1e-6;

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

struct Battery : ::testing::Test {
  model::Bundle bundle = test::loop_bundle(0.004, 30);
  const model::TaskModel& task = bundle.tasks[0];
  Eigen::MatrixXd obs = glitched(test::loop_observations(kT));
  Eigen::MatrixXd Spi = kVar * Eigen::MatrixXd::Identity(3, 3);
  const filter::InnovationGate gate = task.gate(bundle.period);
  /// Reference: the tracker's belief mean after each row (row 0: the initial belief).
  Eigen::MatrixXd ref_mean, ref_sd;

  static Eigen::MatrixXd glitched(Eigen::MatrixXd o) {
    o(5, 0) += 1.0;
    return o;
  }

  void SetUp() override {
    filter::Tracker tr(*task.filter, 1, gate);
    tr.reset(task.initial_mean, task.initial_cov);
    int accepted = 0;
    const int D = task.filter->state_dim();
    ref_mean.resize(kT, D);
    ref_sd.resize(kT, D);
    for (int k = 0; k < kT; ++k) {
      if (k > 0) {
        const filter::StepResult r = tr.update(obs.row(k).transpose(), Spi);
        ASSERT_TRUE(r.ok() || r.code == filter::StepCode::gated) << k;
        accepted += r.ok();
        if (k == 5) {
          ASSERT_EQ(r.code, filter::StepCode::gated);
        }
      }
      ref_mean.row(k) = tr.mean().transpose();
      ref_sd.row(k) = tr.cov().diagonal().cwiseMax(0.0).cwiseSqrt().transpose();
    }
    ASSERT_GT(accepted, 5);
    ASSERT_GT(tr.gated(), 5);
  }
};

}  // namespace

TEST_F(Battery, TandemPredictsFilterSequence) {
  const model::FilteredSequence s = model::filter_sequence(task, obs, Spi, gate);
  for (int k = 0; k < kT; ++k)
    for (int d = 0; d < ref_mean.cols(); ++d) {
      ASSERT_TRUE(same_bits(s.mean(k, d), ref_mean(k, d))) << "row " << k << " component " << d;
      ASSERT_TRUE(same_bits(s.sd(k, d), ref_sd(k, d))) << "row " << k << " component " << d;
    }
}

TEST_F(Battery, TheEvaluationsFilterPredictor) {
  eval::FilterPredictor p(task, 0.004, 7);
  p.reset(kT * 0.004);
  Eigen::VectorXd mean(7), sd(7);
  const Eigen::VectorXd var = Eigen::VectorXd::Constant(3, kVar);
  for (int k = 0; k < kT; ++k) {
    if (k > 0) p.observe(0.004 * k, obs.row(k).transpose(), var);  // false when gated
    p.command(0.004 * k, mean, sd);
    for (int j = 0; j < 7; ++j) {
      ASSERT_TRUE(same_bits(mean(j), ref_mean(k, j))) << "step " << k << " joint " << j;
      ASSERT_TRUE(same_bits(sd(j), ref_sd(k, j))) << "step " << k << " joint " << j;
    }
  }
}

TEST_F(Battery, TheDaemonsControlLoop) {
  const validate::Validator v = test::loop_validator(0.004, std::numeric_limits<double>::infinity());
  rt::ControlLoop loop(bundle, 0, v, rt::ControlLoopOptions{});
  rt::TargetSample out;
  for (int k = 0; k < kT; ++k) {
    const rt::PoseSample p = test::pose_at(obs, k, kVar);
    loop.cycle(0.004 * k, &p, 1, out);
    for (int d = 0; d < ref_mean.cols(); ++d)
      ASSERT_TRUE(same_bits(loop.belief_mean()(d), ref_mean(k, d))) << "step " << k << " component " << d;
    for (int j = 0; j < 7; ++j) {
      const int i = loop.driven_joints()[static_cast<std::size_t>(j)];
      ASSERT_EQ(out.limit_flags[i], 0);
      ASSERT_TRUE(same_bits(out.position[i], ref_mean(k, j))) << "target, step " << k << " joint " << j;
      ASSERT_TRUE(same_bits(out.sigma[i], ref_sd(k, j))) << "sigma, step " << k << " joint " << j;
    }
  }
}

// The first shipped hand-over of task 0 at twice its speed (every other sample at the model's
// period): a person the filter follows through phase slips.
namespace {
Eigen::MatrixXd fast_person(const model::Bundle& b) {
  const Eigen::MatrixXd all =
      model::resample(io::load_task(io::load_manifest(test::synthetic_manifest()), 0).human[0], b.period);
  Eigen::MatrixXd obs((all.rows() + 1) / 2, 3);
  for (Eigen::Index k = 0; k < obs.rows(); ++k) obs.row(k) = all.row(2 * k);
  return obs;
}
}  // namespace

// The daemon's loop on a person the filter must follow through phase slips (the small trained
// model, a shipped hand-over at twice its speed: docs/filter.md "Phase slip"): the same beliefs as
// the tracker's, bit for bit, and its counters say how many poses were taken as slips.
TEST(TrackerUsers, TheDaemonsControlLoopTakesTheTrackersPhaseSlips) {
  const model::Bundle& b = test::small_bundle();
  const model::TaskModel& task = b.tasks[0];
  const Eigen::MatrixXd obs = fast_person(b);
  const Eigen::MatrixXd Spi = kVar * Eigen::MatrixXd::Identity(3, 3);
  filter::Tracker tr(*task.filter, 1, task.gate(b.period));
  tr.reset(task.initial_mean, task.initial_cov);
  const validate::Validator v = test::loop_validator(0.004, std::numeric_limits<double>::infinity());
  rt::ControlLoop loop(b, 0, v, rt::ControlLoopOptions{});
  rt::TargetSample out;
  for (int k = 0; k < obs.rows(); ++k) {
    if (k > 0) tr.update(obs.row(k).transpose(), Spi);
    const rt::PoseSample p = test::pose_at(obs, k, kVar);
    loop.cycle(b.period * k, &p, 1, out);
    for (int d = 0; d < tr.mean().size(); ++d)
      ASSERT_TRUE(same_bits(loop.belief_mean()(d), tr.mean()(d))) << "step " << k << " component " << d;
  }
  ASSERT_GT(tr.slips(), 0) << "the person must slip for the case to mean something";
  EXPECT_EQ(loop.counters().phase_slips, tr.slips());
  EXPECT_EQ(loop.counters().gated_poses, tr.gated());
}

// The C API's tracker on the same fast person, with two glitches 1 km off: the tracker's beliefs
// bit for bit, and tandem_tracker_gate_counts are the tracker's jumps and slips.
TEST(TrackerUsers, TheCApisTrackerCountsTheTrackersJumpsAndSlips) {
  const model::Bundle& b = test::small_bundle();
  const model::TaskModel& task = b.tasks[0];
  Eigen::MatrixXd obs = fast_person(b);
  obs(8, 0) += 1000.0;
  obs(16, 0) += 1000.0;
  const Eigen::MatrixXd Spi = kVar * Eigen::MatrixXd::Identity(3, 3);
  filter::Tracker tr(*task.filter, 1, task.gate(b.period));
  tr.reset(task.initial_mean, task.initial_cov);
  test::TempFile f("slips.json", "");
  model::save_bundle(b, f.path());
  tandem_model* m = nullptr;
  ASSERT_EQ(tandem_model_load(f.path().c_str(), &m), TANDEM_OK) << tandem_last_error();
  tandem_tracker* c = nullptr;
  ASSERT_EQ(tandem_tracker_create(m, task.label.c_str(), &c), TANDEM_OK) << tandem_last_error();
  tandem_model_destroy(m);
  Eigen::VectorXd belief(tr.mean().size());
  for (int k = 0; k < obs.rows(); ++k) {
    if (k > 0) tr.update(obs.row(k).transpose(), Spi);
    const Eigen::VectorXd pi = obs.row(k).transpose();
    const int st = tandem_tracker_observe(c, b.period * k, pi.data(), Spi.data(), nullptr);
    ASSERT_TRUE(st == TANDEM_OK || st == TANDEM_GATED) << tandem_last_error();
    ASSERT_EQ(tandem_tracker_belief(c, nullptr, nullptr, nullptr, belief.data(), nullptr), TANDEM_OK);
    for (int d = 0; d < belief.size(); ++d) ASSERT_TRUE(same_bits(belief(d), tr.mean()(d))) << "step " << k << " component " << d;
  }
  ASSERT_GT(tr.slips(), 0) << "the person must slip for the case to mean something";
  EXPECT_EQ(tr.jumps(), 2);
  long jumps = -1, slips = -1;
  ASSERT_EQ(tandem_tracker_gate_counts(c, &jumps, &slips), TANDEM_OK);
  EXPECT_EQ(jumps, tr.jumps());
  EXPECT_EQ(slips, tr.slips());
  tandem_tracker_counts n{};
  ASSERT_EQ(tandem_tracker_counts_get(c, &n), TANDEM_OK);
  EXPECT_EQ(n.gated, tr.gated());
  ASSERT_EQ(tandem_tracker_gate_counts(c, nullptr, nullptr), TANDEM_OK);
  EXPECT_EQ(tandem_tracker_gate_counts(nullptr, &jumps, &slips), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_NE(std::string(tandem_last_error()).find("tracker is NULL"), std::string::npos);
  tandem_tracker_destroy(c);
}

TEST_F(Battery, TheCApisFilterHandle) {
  test::TempFile f("loop.json", "");
  model::save_bundle(bundle, f.path());
  tandem_model* m = nullptr;
  ASSERT_EQ(tandem_model_load(f.path().c_str(), &m), TANDEM_OK) << tandem_last_error();
  tandem_filter* flt = nullptr;
  ASSERT_EQ(tandem_model_filter(m, task.label.c_str(), &flt), TANDEM_OK) << tandem_last_error();
  const int D = static_cast<int>(ref_mean.cols());
  Eigen::VectorXd mean(D);
  Eigen::MatrixXd P(D, D);  // symmetric: row- and column-major alike
  for (int k = 1; k < kT; ++k) {
    const Eigen::VectorXd pi = obs.row(k).transpose();
    const int st = tandem_filter_step(flt, pi.data(), Spi.data(), mean.data(), P.data());
    ASSERT_TRUE(st == TANDEM_OK || st == TANDEM_GATED) << tandem_last_error();
    for (int d = 0; d < D; ++d) ASSERT_TRUE(same_bits(mean(d), ref_mean(k, d))) << "step " << k << " component " << d;
  }
  tandem_filter_destroy(flt);
  tandem_model_destroy(m);
}

// The C API's tracker (tandem_tracker_*), as a robot controller drives it: an observation at
// each pose's time, then the command at that time (tandemd's target right after the pose); and
// the predict/update split (prepare after each command, update with the next pose). Both equal
// the reference, the glitch gated, bit for bit.
TEST_F(Battery, TheCApisTracker) {
  test::TempFile f("loop.json", "");
  model::save_bundle(bundle, f.path());
  tandem_model* m = nullptr;
  ASSERT_EQ(tandem_model_load(f.path().c_str(), &m), TANDEM_OK) << tandem_last_error();
  tandem_tracker *timed = nullptr, *split = nullptr;
  ASSERT_EQ(tandem_tracker_create(m, task.label.c_str(), &timed), TANDEM_OK) << tandem_last_error();
  ASSERT_EQ(tandem_tracker_create(m, nullptr, &split), TANDEM_OK) << tandem_last_error();
  tandem_model_destroy(m);  // the trackers keep what they need
  const int D = static_cast<int>(ref_mean.cols());
  Eigen::VectorXd mean(7), sd(7), belief(D);
  long gated = 0;
  for (int k = 0; k < kT; ++k) {
    const Eigen::VectorXd pi = obs.row(k).transpose();
    const double t = 10.0 + 0.004 * k;  // any clock: the first observation is t_0
    tandem_step_info info{};
    const int st = tandem_tracker_observe(timed, t, pi.data(), Spi.data(), &info);
    ASSERT_TRUE(st == TANDEM_OK || st == TANDEM_GATED) << tandem_last_error();
    EXPECT_EQ(info.status, st);
    EXPECT_EQ(info.step, k);
    EXPECT_EQ(info.started, k == 0 ? 1 : 0);
    EXPECT_EQ(info.predicted, st == TANDEM_GATED ? 1 : 0);
    if (k == 5) {
      EXPECT_EQ(st, TANDEM_GATED);
    }
    if (k > 0) {
      EXPECT_TRUE(std::isfinite(info.nis) && info.gate_threshold > 0.0);
    }
    if (st == TANDEM_GATED) {
      EXPECT_GT(info.nis, info.gate_threshold);
    }
    gated += st == TANDEM_GATED;
    ASSERT_EQ(tandem_tracker_command(timed, t, mean.data(), sd.data()), TANDEM_OK) << tandem_last_error();
    ASSERT_EQ(tandem_tracker_belief(timed, nullptr, nullptr, nullptr, belief.data(), nullptr), TANDEM_OK);
    const int su = tandem_tracker_update(split, pi.data(), Spi.data(), nullptr);
    ASSERT_EQ(su, st) << tandem_last_error();
    ASSERT_EQ(tandem_tracker_prepare(split), TANDEM_OK) << tandem_last_error();
    Eigen::VectorXd split_belief(D);
    ASSERT_EQ(tandem_tracker_belief(split, nullptr, nullptr, nullptr, split_belief.data(), nullptr), TANDEM_OK);
    for (int d = 0; d < D; ++d) {
      ASSERT_TRUE(same_bits(belief(d), ref_mean(k, d))) << "step " << k << " component " << d;
      ASSERT_TRUE(same_bits(split_belief(d), ref_mean(k, d))) << "split, step " << k << " component " << d;
    }
    for (int j = 0; j < 7; ++j) {
      ASSERT_TRUE(same_bits(mean(j), ref_mean(k, j))) << "command, step " << k << " joint " << j;
      ASSERT_TRUE(same_bits(sd(j), ref_sd(k, j))) << "command sd, step " << k << " joint " << j;
    }
  }
  tandem_tracker_counts n{};
  ASSERT_EQ(tandem_tracker_counts_get(timed, &n), TANDEM_OK);
  EXPECT_EQ(n.gated, gated);
  EXPECT_EQ(n.updates + n.gated, kT - 1);
  EXPECT_EQ(n.failures, 0);
  EXPECT_EQ(n.stale, 0);
  tandem_tracker_destroy(timed);
  tandem_tracker_destroy(split);
}

// The command smoother: the daemon's targets with correction_decay γ equal the evaluation's
// CommandSmoother over its FilterPredictor, command for command (one command per step, the
// daemon's first target after each pose), bit for bit — one filter::CorrectionSmoother.
TEST_F(Battery, TheDaemonsAndTheEvaluationsCommandSmootherAreOne) {
  const double g = 0.5;
  const validate::Validator v = test::loop_validator(0.004, std::numeric_limits<double>::infinity());
  rt::ControlLoopOptions o;
  o.correction_decay = g;
  rt::ControlLoop loop(bundle, 0, v, o);
  eval::FilterPredictor p(task, 0.004, 7);
  eval::CommandSmoother s(p, 7, g);
  s.reset(kT * 0.004);
  Eigen::VectorXd mean(7), sd(7);
  const Eigen::VectorXd var = Eigen::VectorXd::Constant(3, kVar);
  rt::TargetSample out;
  double largest = 0.0;
  for (int k = 0; k < kT; ++k) {
    const rt::PoseSample pose = test::pose_at(obs, k, kVar);
    loop.cycle(0.004 * k, &pose, 1, out);
    if (k > 0) s.observe(0.004 * k, obs.row(k).transpose(), var);  // false when gated
    s.command(0.004 * k, mean, sd);
    largest = std::max(largest, s.offset().norm());
    for (int j = 0; j < 7; ++j) {
      const int i = loop.driven_joints()[static_cast<std::size_t>(j)];
      ASSERT_TRUE(same_bits(out.position[i], mean(j))) << "step " << k << " joint " << j;
      ASSERT_TRUE(same_bits(out.sigma[i], sd(j))) << "step " << k << " joint " << j;
    }
  }
  EXPECT_GT(largest, 1e-5) << "the corrections were too small to test the smoother";
}
