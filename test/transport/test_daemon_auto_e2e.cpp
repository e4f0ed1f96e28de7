// tandemd --task auto end to end over real LCM (udpm on loopback, TTL 0): a two-task model file
// (synthetic hand-over, recognizer trained on generated hand-overs) is loaded, a shipped
// handover_low human (unseen by the recognizer) is replayed, and the daemon must publish
// task_belief_t going from "unknown" to handover_low, targets at rest with task_id -1 until the
// decision and with task_id 1 after it, a status message naming the decision, and every
// target inside the URDF limits. Skips when this machine cannot do multicast on loopback.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <lcm/lcm-cpp.hpp>
#include <mutex>
#include <tandem/daemon_status_t.hpp>
#include <tandem/joint_target_t.hpp>
#include <tandem/task_belief_t.hpp>
#include <thread>
#include <vector>

#include "../model/model_fixture.hpp"
#include "../recognise/handover_recognizer_fixture.hpp"
#include "tandem/io/message_decode.hpp"
#include "tandem/recognise/recognizer_json.hpp"
#include "tandem/transport/daemon_config.hpp"
#include "tandem/transport/pose_replay.hpp"
#include "tandem/validate/validator.hpp"
#include "transport/daemon_fixture.hpp"

extern char** environ;

using namespace tandem;
using namespace std::chrono_literals;

TEST(DaemonEndToEnd, TaskAutoRecognisesTheTaskThenTracksIt) {
  test::DaemonSession d("AUTO", 7693);
  if (!d.lcm.good()) GTEST_SKIP() << test::kNoMulticast;
  const recognise::ModelFile b{test::small_bundle(),
                               std::make_shared<const recognise::TaskRecognizer>(recognise::train_task_recognizer(
                                   test::generated_handover_humans(), test::handover_recognizer_options()))};
  const io::Manifest man = io::load_manifest(test::synthetic_manifest());
  const Eigen::MatrixXd human = io::load_task(man, 1).human[7].position;  // handover_low_08
  ASSERT_TRUE(d.start(b, {"--task", "auto", "--status-rate-hz", "20", "--max-pose-age-s", "0.5", "--max-future-s",
                          "0.5", "--realtime", "false", "--run-for-s", "20"}))
      << "tandemd published nothing";

  // The person: 76 poses, sent every 25 ms (twice the recorded speed; the window is a path).
  transport::ReplayOptions ro;
  ro.lcm_url = d.ch.url;
  ro.channel = d.ch.pose;
  ro.period = 0.025;
  ro.sigma = 1e-3;
  EXPECT_EQ(transport::replay_poses(human, ro).sent, human.rows());
  std::this_thread::sleep_for(200ms);
  const int wstatus = d.run->stop();
  EXPECT_TRUE(WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) << "tandemd exit status " << wstatus;

  std::lock_guard<std::mutex> l(d.col.mu);
  // Beliefs: unknown first, handover_low at the end; the one-vs-rest probabilities as published.
  ASSERT_FALSE(d.col.beliefs.empty());
  EXPECT_EQ(d.col.beliefs.front().decision, -1);
  EXPECT_EQ(d.col.beliefs.front().decision_name, "unknown");
  const auto& last = d.col.beliefs.back();
  ASSERT_EQ(last.num_tasks, 2);
  EXPECT_EQ(last.task_names[0], "handover_mid");
  EXPECT_EQ(last.task_names[1], "handover_low");
  EXPECT_EQ(last.decision, 1);
  EXPECT_EQ(last.decision_name, "handover_low");
  EXPECT_EQ(last.observed_fraction, 1.0);
  EXPECT_GE(last.probability[1], 0.55);
  EXPECT_NEAR(last.normalised[0] + last.normalised[1], 1.0, 1e-12);
  int changes = 0;
  for (std::size_t i = 1; i < d.col.beliefs.size(); ++i) changes += d.col.beliefs[i].decision != d.col.beliefs[i - 1].decision;
  EXPECT_EQ(changes, 1);
  bool named = false;
  for (const auto& s : d.col.status) named = named || s.message == "task decision: handover_low";
  EXPECT_TRUE(named) << "no status message names the decision";

  // Targets: at rest and task -1 until the decision, then task 1; all inside the URDF limits.
  const transport::DaemonConfig dc;
  validate::ValidatorConfig vc;
  vc.rest.assign(dc.rest.begin(), dc.rest.end());
  const validate::Validator v = validate::Validator::from_urdf_file(TANDEM_URDF, vc);
  std::size_t first = d.col.targets.size();
  std::int64_t last_pose_seq = -1;
  for (std::size_t i = 0; i < d.col.targets.size(); ++i) {
    const auto& t = d.col.targets[i];
    ASSERT_TRUE(t.valid);
    ASSERT_GE(t.pose_seq, last_pose_seq) << "target " << i << ": pose_seq went back";
    last_pose_seq = t.pose_seq;
    for (int j = 0; j < 14; ++j) {
      ASSERT_TRUE(std::isfinite(t.position[j]) && std::isfinite(t.velocity[j]) && std::isfinite(t.sigma[j]));
      ASSERT_GE(t.position[j], v.lower()(j));
      ASSERT_LE(t.position[j], v.upper()(j));
      ASSERT_LE(std::abs(t.velocity[j]), v.max_velocity()(j) * (1 + 1e-9));
    }
    if (first == d.col.targets.size() && t.task_id == 1) first = i;
    if (first == d.col.targets.size()) {
      ASSERT_EQ(t.task_id, -1) << "target " << i;
      for (int j = 0; j < 14; ++j) ASSERT_EQ(t.position[j], dc.rest[static_cast<std::size_t>(j)]) << "target " << i;
    } else {
      ASSERT_EQ(t.task_id, 1) << "target " << i;
    }
  }
  ASSERT_LT(first, d.col.targets.size()) << "no target from the decided task";
  EXPECT_EQ(d.col.targets.back().pose_seq, human.rows() - 1);
  double moved = 0.0;
  for (int j = 0; j < 14; ++j)
    moved = std::max(moved, std::abs(d.col.targets.back().position[j] - dc.rest[static_cast<std::size_t>(j)]));
  EXPECT_GT(moved, 0.05) << "the decided task's filter must move the arm";
  std::printf("tandemd --task auto: %zu beliefs (last: %s, eta %.3f / %.3f), %zu targets, task 1 from target %zu "
              "(pose %lld), arm moved up to %.2f rad from rest\n",
              d.col.beliefs.size(), last.decision_name.c_str(), last.probability[0], last.probability[1],
              d.col.targets.size(), first, static_cast<long long>(d.col.targets[first].pose_seq), moved);
}

// --task auto on a multi-task model without a recognizer is refused with the reason (before LCM
// is opened); on a one-task model it runs that task.
#include "tandem/core/error.hpp"
#include "tandem/transport/daemon.hpp"

TEST(DaemonConfigAuto, MultiTaskModelWithoutRecognizerIsRefused) {
  const model::Bundle b = test::small_bundle();  // saved without a recognizer
  test::TempFile f("model.json", "");
  model::save_bundle(b, f.path());
  transport::DaemonConfig cfg;
  cfg.model = f.path();
  cfg.urdf = TANDEM_URDF;
  cfg.task = "auto";
  cfg.realtime = false;
  try {
    transport::Daemon d(cfg);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("2 tasks and no task recognizer"), std::string::npos) << e.what();
  }
}
