// Task switching (tandemd --task auto) at the control-loop level, without LCM, on the two-task
// synthetic hand-over model (handover_mid, handover_low) with a recognizer trained on generated
// hand-overs (another seed): a shipped human of each task, unseen by the recognizer, is recognised, the decided task's
// filter (replaying the buffered window) gives the targets, equal to the offline filter of that
// task from the start of the stream; people moving in undemonstrated ways or not at all stay "unknown" and
// get the rest target only; a new person after a human-lost gap restarts recognition.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "../model/model_fixture.hpp"
#include "../recognise/handover_recognizer_fixture.hpp"
#include "loop_fixture.hpp"
#include "tandem/core/error.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "tandem/recognise/bundle_recognizer.hpp"
#include "tandem/recognise/novelty_monitor.hpp"
#include "tandem/recognise/recognizer_json.hpp"
#include "tandem/runtime/task_switch.hpp"
#include "runtime/loop_fixture.hpp"

using namespace tandem;
using namespace tandem::runtime;
using tandem::transport::DaemonConfig;

namespace {

constexpr double kLoopPeriod = 0.004;
double dc_accel() { return DaemonConfig{}.accel_limit; }

const io::Manifest& manifest() {
  static const io::Manifest m = io::load_manifest(test::synthetic_manifest());
  return m;
}

// The small two-task bundle, and its recognizer trained on 30 generated hand-overs per task
// (recognise/handover_recognizer_fixture.hpp): the shipped demonstrations are unseen by it. The
// recognizer is read back from its JSON form, as the daemon has it from the model file.
const model::Bundle& switch_bundle() { return test::small_bundle(); }

const recognise::TaskRecognizer& switch_recognizer() {
  static const recognise::TaskRecognizer r = recognise::checked_recognizer(
      nlohmann::json(
          recognise::train_task_recognizer(test::generated_handover_humans(), test::handover_recognizer_options())),
      recognise::task_labels(switch_bundle()), switch_bundle().obs_dim());
  return r;
}

// Shipped human stream i of task t (unseen by the recognizer), at the model's period.
Eigen::MatrixXd shipped_human(int t, int i = 7) {
  return io::load_task(manifest(), t).human[static_cast<std::size_t>(i)].position;
}

ControlLoopOptions options() {
  ControlLoopOptions o = test::loop_options();
  o.loop_period_s = kLoopPeriod;
  o.tracking.predict_after_s = 0.2;  // poses come every 50 ms (the model period)
  o.tracking.lost_after_s = 1.0;
  return o;
}

// tandemd's validator (DaemonConfig defaults: rest, TCP box reaching 0.3 m behind the body, as
// the synthetic hand-overs need; the acceleration limit a_max).
validate::Validator daemon_validator(double a_max) {
  const DaemonConfig dc;
  validate::ValidatorConfig vc;
  vc.period = kLoopPeriod;
  vc.acceleration_limit = a_max;
  vc.rest.assign(dc.rest.begin(), dc.rest.end());
  for (auto& arm : vc.arms) {
    arm.box_lower = Eigen::Vector3d(dc.workspace_min[0], dc.workspace_min[1], dc.workspace_min[2]);
    arm.box_upper = Eigen::Vector3d(dc.workspace_max[0], dc.workspace_max[1], dc.workspace_max[2]);
  }
  return validate::Validator::from_urdf_file(TANDEM_URDF, vc);
}

const validate::Validator& validator() {
  static const validate::Validator v = daemon_validator(dc_accel());
  return v;
}

// Without the acceleration limit (the velocity limit stays), to compare targets with the filter.
const validate::Validator& velocity_validator() {
  static const validate::Validator v = daemon_validator(std::numeric_limits<double>::infinity());
  return v;
}

// One recorded cycle.
struct Cycle {
  TargetSample out;
  int pose = -1;      // index of the pose given in this cycle, or -1
  int task = -1;      // loop.task() after the cycle
  bool catching_up = false;
  Eigen::VectorXd mean;  // active loop's belief mean after the cycle
};

// Poses of `obs` one per model period (12.5 loop cycles), starting at cycle `c0`; then `tail`
// cycles without poses.
// prepare: call loop.prepare() after every cycle, as tandemd does after every target.
std::vector<Cycle> drive(TaskSwitchingLoop& loop, const Eigen::MatrixXd& obs, int tail = 0, long c0 = 0,
                         int pose_offset = 0, bool prepare = false) {
  const double cycles_per_pose = switch_bundle().period / kLoopPeriod;
  const long last = c0 + std::lround(cycles_per_pose * static_cast<double>(obs.rows() - 1)) + tail;
  std::vector<Cycle> rec;
  int k = 0;
  for (long c = c0; c <= last; ++c) {
    Cycle r;
    PoseSample p;
    int n = 0;
    if (k < obs.rows() && c == c0 + std::lround(cycles_per_pose * k)) {
      p = test::pose_at(obs, k);
      p.seq = pose_offset + k;
      p.utime = 1000 + std::llround(1e6 * kLoopPeriod * static_cast<double>(c));  // measured as it arrives
      r.pose = k++;
      n = 1;
    }
    loop.cycle(kLoopPeriod * static_cast<double>(c), &p, n, r.out);
    if (prepare) loop.prepare();
    r.task = loop.task();
    r.catching_up = loop.catching_up();
    r.mean = loop.active_loop().belief_mean();
    rec.push_back(std::move(r));
  }
  return rec;
}

void expect_safe(const TargetSample& t, const TargetSample* prev) { test::expect_within_limits(validator(), t, prev); }

// Every cycle publishes the rest configuration exactly, as "unknown" (no task, no belief).
void expect_rest_unknown(const std::vector<Cycle>& rec, const char* who) {
  const validate::Validator& v = validator();
  for (std::size_t c = 0; c < rec.size(); ++c) {
    const TargetSample& t = rec[c].out;
    ASSERT_EQ(rec[c].task, -1) << who << " cycle " << c;
    ASSERT_EQ(t.task_id, -1) << who << " cycle " << c;
    ASSERT_EQ(t.mode, static_cast<int>(Mode::waiting)) << who << " cycle " << c;
    for (int i = 0; i < kYumiJoints; ++i) {
      ASSERT_EQ(t.position[i], v.rest()(i)) << who << " cycle " << c << " joint " << i;
      ASSERT_EQ(t.velocity[i], 0.0);
      ASSERT_EQ(t.sigma[i], 0.0);
      ASSERT_EQ(t.limit_flags[i], 0);
    }
  }
}

}  // namespace

TEST(TaskSwitch, EachTaskIsRecognisedAndItsFilterDrivesTheTargets) {
  const model::Bundle& b = switch_bundle();
  const Eigen::MatrixXd Sp = 1e-6 * Eigen::MatrixXd::Identity(3, 3);
  int right = 0;
  for (int d = 0; d < 2; ++d)
    for (int i = 0; i < 8; ++i) {
      const std::string who = b.tasks[static_cast<std::size_t>(d)].label + "_0" + std::to_string(i + 1);
      SCOPED_TRACE(who);
      TaskSwitchingLoop loop(b, kAutoTask, &switch_recognizer(), velocity_validator(), options());
      const Eigen::MatrixXd obs = shipped_human(d, i);
      const std::vector<Cycle> rec = drive(loop, obs);
      const model::FilteredSequence ref = model::filter_sequence(b.tasks[static_cast<std::size_t>(d)], obs, Sp,
                                                                filter::InnovationGate::off());
      const model::FilteredSequence other =
          model::filter_sequence(b.tasks[static_cast<std::size_t>(1 - d)], obs, Sp,
                                 filter::InnovationGate::off());

      ASSERT_EQ(loop.task(), d);
      TaskBelief tb;
      loop.belief(tb);
      EXPECT_EQ(tb.decision, d);
      EXPECT_GE(tb.probability[d], switch_recognizer().rule().release);  // kept by hysteresis
      EXPECT_EQ(loop.switch_counters().switches, 1);
      EXPECT_EQ(loop.belief_changes(), 1);

      // Before the decision: the rest target, task unknown. After: task d, every cycle.
      std::size_t first = 0;
      while (first < rec.size() && rec[first].task != d) ++first;
      ASSERT_LT(first, rec.size());
      const int decided_pose = rec[first].pose;
      expect_rest_unknown(std::vector<Cycle>(rec.begin(), rec.begin() + static_cast<long>(first)), "before");
      int matched = 0, pose_cycles = 0, replay_cycles = 0;
      double max_dev = 0.0, other_gap = 0.0, err_d = 0.0, err_o = 0.0;
      for (std::size_t c = first; c < rec.size(); ++c) {
        ASSERT_EQ(rec[c].task, d);
        ASSERT_EQ(rec[c].out.task_id, d);
        if (c > 0) expect_safe(rec[c].out, &rec[c - 1].out);
        replay_cycles += rec[c].catching_up;
        if (rec[c].pose < 0 || rec[c].catching_up) continue;
        // Caught up: the belief is the offline filter of task d from the stream's first pose.
        const int k = rec[c].pose;
        ++pose_cycles;
        for (int j = 0; j < b.layout.dim(); ++j) {
          max_dev = std::max(max_dev, std::abs(rec[c].mean(j) - ref.mean(k, j)));
          other_gap = std::max(other_gap, std::abs(ref.mean(k, j) - other.mean(k, j)));
        }
        // The published target follows task d's mean (not the other task's), rate-limited.
        const auto& joints = loop.driven_joints();
        double e_d = 0.0, e_o = 0.0;
        for (std::size_t j = 0; j < joints.size(); ++j) {
          const auto jj = static_cast<Eigen::Index>(j);
          e_d = std::max(e_d, std::abs(rec[c].out.position[joints[j]] - ref.mean(k, jj)));
          e_o = std::max(e_o, std::abs(rec[c].out.position[joints[j]] - other.mean(k, jj)));
        }
        err_d += e_d;
        err_o += e_o;
        bool clamped = false;
        for (int jt = 0; jt < kYumiJoints; ++jt) clamped = clamped || rec[c].out.limit_flags[jt] != 0;
        if (clamped) continue;
        ++matched;  // not rate-limited: the target is the mean itself
        for (std::size_t j = 0; j < joints.size(); ++j)
          EXPECT_NEAR(rec[c].out.position[joints[j]], ref.mean(k, static_cast<Eigen::Index>(j)), 1e-9)
              << "pose " << k << " joint " << j;
      }
      EXPECT_LT(max_dev, 1e-9);
      EXPECT_GT(other_gap, 0.05) << "the two tasks' filters must differ for this test to mean anything";
      EXPECT_GE(pose_cycles, static_cast<int>(obs.rows()) - decided_pose - 1);
      ASSERT_GT(pose_cycles, 0);
      err_d /= pose_cycles;
      err_o /= pose_cycles;
      EXPECT_LT(err_d, 0.5 * err_o) << "mean max-joint distance to task " << d << "'s mean vs the other's";
      EXPECT_EQ(loop.switch_counters().replayed_poses, decided_pose);  // the poses before the decision
      right += loop.task() == d;
      std::printf("task switch, unseen %s (%d poses): decided at pose %d (eta %.3f / %.3f), replayed in %d "
                  "cycles; belief = the task's offline filter to %.0e; |target - its mean| %.3f rad (the "
                  "other task's %.3f), equal on %d of %d pose cycles (the rest rate-limited)\n",
                  who.c_str(), static_cast<int>(obs.rows()), decided_pose, tb.probability[0], tb.probability[1],
                  replay_cycles, max_dev, err_d, err_o, matched, pose_cycles);
    }
  EXPECT_EQ(right, 16);
}

// The split filter step (the prediction made by prepare() after a target, the update on the
// next pose) changes nothing: through a decision, the replay, tracking, a human-lost gap, a new
// person (recognition restarts, the loop resets) and a decision for the other task, every
// target and the active loop's belief are bit-identical to the same run without prepare()
// calls (there a prediction is made only when the hold between poses needs it, or on the spot
// by the step). The prediction is the active task's: after each switch the new task's loop
// makes its own.
bool same_target(const TargetSample& a, const TargetSample& b) {
  // Field by field: memcmp would also compare the struct's padding bytes, which hold whatever
  // the stack held before (a test run earlier in the same process made that differ).
  bool same = a.utime == b.utime && a.seq == b.seq && a.pose_seq == b.pose_seq && a.pose_utime == b.pose_utime &&
              a.task_id == b.task_id && a.mode == b.mode && a.answers_kernel_utime == b.answers_kernel_utime;
  for (int i = 0; i < kYumiJoints; ++i)
    same = same && a.position[i] == b.position[i] && a.velocity[i] == b.velocity[i] &&
           a.sigma[i] == b.sigma[i] && a.limit_flags[i] == b.limit_flags[i];
  return same;
}

bool same_cycles(const std::vector<Cycle>& a, const std::vector<Cycle>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t c = 0; c < a.size(); ++c)
    if (!same_target(a[c].out, b[c].out) || a[c].mean != b[c].mean || a[c].task != b[c].task) return false;
  return true;
}

TEST(TaskSwitch, PreparedPredictionsChangeNoTargetAndBelongToTheActiveTask) {
  const model::Bundle& b = switch_bundle();
  // Without the novelty test, which prepare() would also run (and decide after): the split step
  // alone is compared with the step on the spot.
  TaskSwitchOptions sw;
  sw.novelty = false;
  TaskSwitchingLoop plain(b, kAutoTask, &switch_recognizer(), validator(), options(), sw);
  TaskSwitchingLoop split(b, kAutoTask, &switch_recognizer(), validator(), options(), sw);
  const Eigen::MatrixXd mid = shipped_human(0), low = shipped_human(1, 3);
  long c0 = 0;
  int segment = 0;
  for (const Eigen::MatrixXd* who : {&mid, &low, &mid}) {
    const std::vector<Cycle> r0 = drive(plain, *who, 300, c0, 1000 * segment, false);
    const std::vector<Cycle> r1 = drive(split, *who, 300, c0, 1000 * segment, true);
    EXPECT_TRUE(same_cycles(r0, r1)) << "person " << segment;
    EXPECT_EQ(split.task(), who == &low ? 1 : 0) << "person " << segment;
    c0 += static_cast<long>(r0.size());
    ++segment;
  }
  EXPECT_EQ(split.switch_counters().switches, 3);
  EXPECT_EQ(split.switch_counters().persons, 3);
  const LoopCounters cp = plain.counters(), cs = split.counters();
  EXPECT_EQ(cs.filter_steps, cp.filter_steps);
  EXPECT_EQ(cs.predict_steps, cp.predict_steps);
  EXPECT_EQ(cs.filter_failures, 0);
  EXPECT_LT(cp.prepared_steps, cs.prepared_steps);  // without prepare(): only the hold's
  // Prepared: every step but some of the replayed poses' (up to 4 per cycle: only the first
  // of a cycle finds its prediction made; the first replayed pose starts the belief).
  EXPECT_LT(cs.prepared_steps, cs.filter_steps);
  EXPECT_GE(cs.prepared_steps + split.switch_counters().replayed_poses, cs.filter_steps);
  std::printf("task switch, split step: %lld of %lld filter steps had their prediction made ahead, "
              "targets and beliefs bit-identical to predicting on the spot\n",
              static_cast<long long>(cs.prepared_steps), static_cast<long long>(cs.filter_steps));
}

TEST(TaskSwitch, UnseenAndMotionlessPeopleStayUnknownAtRest) {
  const model::Bundle& b = switch_bundle();
  const Eigen::MatrixXd mid = shipped_human(0);
  // An undemonstrated motion from a demonstrated start: the hand goes down instead of towards
  // the robot (the mid hand-over's approach in x turned into -z).
  Eigen::MatrixXd down = mid;
  down.col(2) = mid.col(2).array() - (mid(0, 0) - mid.col(0).array());
  down.col(0).setConstant(mid(0, 0));
  // Motionless at a demonstrated start, exactly, and with 2 mm tracking noise.
  const Eigen::MatrixXd still = mid.row(0).replicate(60, 1);
  std::mt19937_64 rng(3);
  const Eigen::MatrixXd jitter = mid.row(0).replicate(100, 1) + 0.002 * test::randn(100, 3, rng);
  const std::pair<const char*, const Eigen::MatrixXd*> people[] = {
      {"hand going down", &down}, {"motionless", &still}, {"standing with 2 mm noise", &jitter}};
  for (const auto& [who, obs] : people) {
    TaskSwitchingLoop loop(b, kAutoTask, &switch_recognizer(), validator(), options());
    const std::vector<Cycle> rec = drive(loop, *obs, 20);
    expect_rest_unknown(rec, who);
    TaskBelief tb;
    loop.belief(tb);
    EXPECT_EQ(tb.decision, -1) << who;
    EXPECT_EQ(loop.belief_changes(), 0) << who;
    EXPECT_EQ(loop.counters().filter_steps, 0) << who << ": no filter runs while unknown";
    std::printf("task switch, %s person: unknown throughout, eta %.3f / %.3f, window %.0f %%\n", who,
                tb.probability[0], tb.probability[1], 100.0 * tb.progress);
  }
}

// The novelty test runs in prepare() (as tandemd calls it after every target). Stepping back —
// the hand's x mirrored about its start — is neither task, and the classifiers alone decide a
// task for it; the tasks' filters do not explain it, so the robot stays at rest. The shipped
// hand-overs are still decided, each as its own task.
TEST(TaskSwitch, NoveltyKeepsAMotionOfNoTaskAtRestAndLetsTheHandOversThrough) {
  const model::Bundle& b = switch_bundle();
  int classifier_decided = 0;
  for (int t = 0; t < 2; ++t)
    for (int i : {2, 5, 7}) {
      Eigen::MatrixXd back = shipped_human(t, i);
      back.col(0) = 2.0 * back(0, 0) - back.col(0).array();
      Eigen::VectorXi dec;
      recognise::recognise_stream(switch_recognizer(), back, nullptr, &dec);
      const bool decided = (dec.array() >= 0).any();
      classifier_decided += decided;
      TaskSwitchingLoop loop(b, kAutoTask, &switch_recognizer(), validator(), options());
      const std::vector<Cycle> rec = drive(loop, back, 20, 0, 0, true);
      expect_rest_unknown(rec, "stepping back");
      EXPECT_EQ(loop.belief_changes(), 0);
      EXPECT_EQ(loop.switch_counters().novelty_vetoes, decided ? 1 : 0) << "task " << t << " stream " << i;
      std::printf("task switch, stepping back from %s %d: classifiers alone %s, with the novelty test unknown "
                  "throughout (novelty %.1f / %.1f, threshold %.1f)\n",
                  b.tasks[static_cast<size_t>(t)].label.c_str(), i, decided ? "decide" : "unknown",
                  loop.novelty()->average(0), loop.novelty()->average(1), loop.novelty()->threshold());
    }
  EXPECT_GE(classifier_decided, 3) << "the classifiers alone should decide a task for most of these";
  int right = 0;
  for (int t = 0; t < 2; ++t)
    for (int i = 0; i < 8; ++i) {
      TaskSwitchingLoop loop(b, kAutoTask, &switch_recognizer(), validator(), options());
      drive(loop, shipped_human(t, i), 0, 0, 0, true);
      right += loop.task() == t;
      EXPECT_NE(loop.task(), 1 - t) << "shipped " << t << " " << i;
    }
  std::printf("task switch with the novelty test: %d / 16 shipped hand-overs decided right\n", right);
  EXPECT_GE(right, 15);
}

// The loop's novelty test is `tandem recognize`'s (recognise::novelty_stream) on the same
// samples, whenever they arrive: poses that reach the loop up to 8 ms early or late (their
// utime the sample's time) give, pose by pose until the decision, the same moving averages and
// the same outcome — in particular a decision is not taken with the averages of the pose
// before. Stepping back (vetoed throughout) and shipped hand-overs (decided).
TEST(TaskSwitch, TheNoveltyTestDecidesAsTandemRecognizeWhateverThePosesArrival) {
  const model::Bundle& b = switch_bundle();
  int compared_decisions = 0, vetoed_streams = 0;
  for (int t = 0; t < 2; ++t)
    for (int i : {2, 5}) {
      for (bool back : {false, true}) {
        Eigen::MatrixXd obs = shipped_human(t, i);
        if (back) obs.col(0) = 2.0 * obs(0, 0) - obs.col(0).array();
        io::Demonstration demo;
        demo.position = obs;
        demo.time = Eigen::VectorXd::LinSpaced(obs.rows(), 0.0, b.period * static_cast<double>(obs.rows() - 1));
        const recognise::NoveltyTrace ref = recognise::novelty_stream(b, switch_recognizer(), demo);
        TaskSwitchingLoop loop(b, kAutoTask, &switch_recognizer(), validator(), options());
        const double cycles_per_pose = b.period / kLoopPeriod;
        TargetSample out;
        long c = 0;
        for (int k = 0; k < obs.rows() && loop.task() < 0; ++k) {
          const long arrive = std::lround(cycles_per_pose * k) + (k * 7) % 5 - 2;  // −2 … +2 cycles
          for (; c < arrive; ++c) {
            loop.cycle(kLoopPeriod * static_cast<double>(c), nullptr, 0, out);
            loop.prepare();
          }
          PoseSample p = test::pose_at(obs, k, 0.0);  // Σ_π = 0, as novelty_stream has it
          p.utime = 1000 + std::llround(1e6 * b.period * k);  // the sample's time
          loop.cycle(kLoopPeriod * static_cast<double>(c++), &p, 1, out);
          loop.prepare();
          for (int task = 0; task < 2; ++task) {
            ASSERT_NEAR(loop.novelty()->average(task), ref.average(k, task), 1e-9) << "pose " << k;
            ASSERT_NEAR(loop.novelty()->margin(task), ref.margin(k, task), 1e-9) << "pose " << k;
          }
          ASSERT_EQ(loop.task(), ref.decision(k)) << "pose " << k << (back ? " stepping back" : "");
          compared_decisions += ref.decision(k) >= 0;
        }
        vetoed_streams += back && (ref.classifier.array() >= 0).any() && (ref.decision.array() < 0).all();
      }
    }
  EXPECT_EQ(compared_decisions, 4) << "every hand-over decided, each at the same pose";
  EXPECT_GE(vetoed_streams, 2) << "the classifiers alone should decide a task for most of these";
}

TEST(TaskSwitch, WithoutReplayTheBeliefStartsAtTheDecidingPose) {
  const model::Bundle& b = switch_bundle();
  TaskSwitchOptions sw;
  sw.replay = false;
  TaskSwitchingLoop loop(b, kAutoTask, &switch_recognizer(), validator(), options(), sw);
  const Eigen::MatrixXd obs = shipped_human(1);
  const std::vector<Cycle> rec = drive(loop, obs);
  ASSERT_EQ(loop.task(), 1);
  std::size_t first = 0;
  while (rec[first].task != 1) ++first;
  const int j = rec[first].pose;
  const model::FilteredSequence ref = model::filter_sequence(
      b.tasks[1], obs.bottomRows(obs.rows() - j), 1e-6 * Eigen::MatrixXd::Identity(3, 3),
      filter::InnovationGate::off());
  double dev = 0.0;
  for (std::size_t c = first; c < rec.size(); ++c) {
    EXPECT_FALSE(rec[c].catching_up);
    if (rec[c].pose >= 0)
      dev = std::max(dev, (rec[c].mean - ref.mean.row(rec[c].pose - j).transpose()).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(dev, 1e-9);
  EXPECT_EQ(loop.switch_counters().replayed_poses, 0);
}

TEST(TaskSwitch, ANewPersonAfterAHumanLostGapRestartsRecognitionAndTheRobotHolds) {
  const model::Bundle& b = switch_bundle();
  const validate::Validator& v = validator();
  TaskSwitchingLoop loop(b, kAutoTask, &switch_recognizer(), v, options());
  const Eigen::MatrixXd mid = shipped_human(0);
  // The first person does a whole mid hand-over, then leaves for 1.5 s (> lost_after_s = 1 s).
  std::vector<Cycle> rec = drive(loop, mid, 375);
  ASSERT_EQ(loop.task(), 0);
  EXPECT_EQ(rec.back().out.mode, static_cast<int>(Mode::human_lost));
  double away = 0.0;
  for (int i = 0; i < kYumiJoints; ++i) away = std::max(away, std::abs(rec.back().out.position[i] - v.rest()(i)));
  EXPECT_GT(away, 0.05) << "the robot must have moved for this test to mean anything";
  // A second person stands still: recognition restarts, unknown, and the robot holds.
  const Eigen::MatrixXd still = mid.row(0).replicate(80, 1);
  const long c0 = static_cast<long>(rec.size());
  const TargetSample before = rec.back().out;
  const std::vector<Cycle> rec2 = drive(loop, still, 0, c0, 1000);
  EXPECT_EQ(loop.switch_counters().persons, 2);
  EXPECT_EQ(loop.switch_counters().withdrawn, 1);
  EXPECT_EQ(loop.belief_changes(), 2);
  EXPECT_EQ(loop.mode(), Mode::human_lost);
  for (std::size_t c = 0; c < rec2.size(); ++c) {
    ASSERT_EQ(rec2[c].task, -1);
    ASSERT_EQ(rec2[c].out.task_id, -1);
    ASSERT_EQ(rec2[c].out.mode, static_cast<int>(Mode::human_lost));
    expect_safe(rec2[c].out, c > 0 ? &rec2[c - 1].out : &before);
    for (int i = 0; i < kYumiJoints; ++i) {
      ASSERT_EQ(rec2[c].out.position[i], before.position[i]) << "cycle " << c << " joint " << i;
      ASSERT_EQ(rec2[c].out.sigma[i], 0.0);
    }
  }
  TaskBelief tb;
  loop.belief(tb);
  EXPECT_EQ(tb.decision, -1);
  EXPECT_EQ(tb.progress, 0.0);
  // A third person does a low hand-over: decided, and the low loop takes over from the held target.
  const std::vector<Cycle> rec3 =
      drive(loop, shipped_human(1), 0, c0 + static_cast<long>(rec2.size()) + 300, 2000);
  EXPECT_EQ(loop.task(), 1);
  EXPECT_EQ(loop.switch_counters().persons, 3);
  expect_safe(rec3.front().out, &rec2.back().out);
  for (std::size_t c = 1; c < rec3.size(); ++c) expect_safe(rec3[c].out, &rec3[c - 1].out);
}

TEST(TaskSwitch, FixedTaskIsTheControlLoop) {
  const model::Bundle& b = switch_bundle();
  TaskSwitchingLoop sw(b, 1, nullptr, validator(), options());
  ControlLoop ref(b, 1, validator(), options());
  EXPECT_FALSE(sw.automatic());
  EXPECT_EQ(sw.task(), 1);
  const Eigen::MatrixXd obs = shipped_human(1);
  TargetSample a, r;
  for (int k = 0; k < obs.rows(); ++k) {
    const PoseSample p = test::pose_at(obs, k);
    sw.cycle(0.05 * k, &p, 1, a);
    ref.cycle(0.05 * k, &p, 1, r);
    ASSERT_TRUE(same_target(a, r)) << "pose " << k;
  }
  TaskBelief tb;
  sw.belief(tb);
  EXPECT_EQ(tb.decision, 1);
  EXPECT_EQ(tb.probability[1], 1.0);
  EXPECT_EQ(tb.probability[0], 0.0);
  EXPECT_EQ(sw.counters().filter_steps, ref.counters().filter_steps);
}

TEST(TaskSwitch, RefusesAutomaticModeWithoutAMatchingRecognizer) {
  const model::Bundle& b = switch_bundle();
  auto error_of = [&](auto&& make) -> std::string {
    try {
      make();
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error_of([&] { TaskSwitchingLoop(b, kAutoTask, nullptr, validator(), options()); })
                .find("needs the model's task recognizer"),
            std::string::npos);
  EXPECT_NE(error_of([&] { TaskSwitchingLoop(b, 2, nullptr, validator(), options()); }).find("does not exist"),
            std::string::npos);
  // A recognizer whose tasks are in the other order.
  std::vector<recognise::TaskData> data = recognise::manifest_task_data(manifest());
  std::swap(data[0], data[1]);
  const recognise::TaskRecognizer swapped = recognise::train_task_recognizer(data);
  EXPECT_NE(error_of([&] { TaskSwitchingLoop(b, kAutoTask, &swapped, validator(), options()); })
                .find("recognizer task 0 is 'handover_low', the model's is 'handover_mid'"),
            std::string::npos);
  TaskSwitchOptions sw;
  sw.buffer_poses = 0;
  EXPECT_NE(error_of([&] { TaskSwitchingLoop(b, kAutoTask, &switch_recognizer(), validator(), options(), sw); })
                .find("buffer_poses"),
            std::string::npos);
}
