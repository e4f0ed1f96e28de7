// Demonstrations and human streams from LCM logs (tandem/io/lcm_log.hpp), written here with
// LCM's own event-log writer: the robot interpolated at the pose times against the analytic
// values, every skipped pose counted, bad messages rejected with the event; and a manifest of
// LCM logs trains the same model, bit for bit, as the CSVs the logs were made from.
#include <gtest/gtest.h>
#include <lcm/eventlog.h>

#include <Eigen/Core>
#include <cmath>
#include <filesystem>
#include <limits>
#include <tandem/human_pose_t.hpp>
#include <tandem/robot_joint_state_t.hpp>
#include <vector>

#include "model/model_fixture.hpp"
#include "tandem/core/error.hpp"
#include "tandem/io/lcm_log.hpp"
#include "tandem/io/manifest.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "tandem/model/training.hpp"
#include "test_util.hpp"

namespace io = tandem::io;
namespace model = tandem::model;

namespace {

class LogWriter {
 public:
  explicit LogWriter(const std::string& path) : log_(lcm_eventlog_create(path.c_str(), "w")) {}
  ~LogWriter() {
    if (log_) lcm_eventlog_destroy(log_);
  }
  template <class Msg>
  void write(const std::string& channel, const Msg& m) {
    std::vector<char> buf(static_cast<size_t>(m.getEncodedSize()));
    m.encode(buf.data(), 0, static_cast<int>(buf.size()));
    raw(channel, buf);
  }
  void raw(const std::string& channel, std::vector<char> data) {
    lcm_eventlog_event_t e{};
    e.eventnum = n_++;
    e.timestamp = 0;
    e.channellen = static_cast<int32_t>(channel.size());
    e.datalen = static_cast<int32_t>(data.size());
    e.channel = const_cast<char*>(channel.c_str());
    e.data = data.data();
    lcm_eventlog_write_event(log_, &e);
  }

 private:
  lcm_eventlog_t* log_;
  int64_t n_ = 0;
};

tandem::human_pose_t pose(double t, double x, double y, double z, double var = 0.0) {
  tandem::human_pose_t p{};
  p.utime = static_cast<int64_t>(std::llround(t * 1e6));
  p.position[0] = x;
  p.position[1] = y;
  p.position[2] = z;
  p.orientation[0] = 1.0;
  for (int i = 0; i < 3; ++i) p.position_cov[i][i] = var;
  return p;
}

tandem::robot_joint_state_t state(double t, const std::vector<double>& q) {
  tandem::robot_joint_state_t r{};
  r.utime = static_cast<int64_t>(std::llround(t * 1e6));
  for (size_t j = 0; j < q.size(); ++j) r.position[j] = q[j];
  return r;
}

std::string temp_path(const std::string& name) {
  const auto d = std::filesystem::temp_directory_path() / ("tandem_lcmlog_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return (d / name).string();
}

}  // namespace

TEST(LcmLog, RobotInterpolatedAtPoseTimesAndSkipsCounted) {
  const std::string path = temp_path("pairs.lcmlog");
  const double t0 = 1.7e9;  // an absolute sender clock
  {
    LogWriter w(path);
    // Robot at 100 Hz, joints 3 and 5 linear in time: q3 = 0.1 + 2 t, q5 = −1 + 0.5 t.
    for (int k = 0; k <= 200; ++k) {
      const double t = 0.01 * k;
      std::vector<double> q(14, 0.0);
      q[3] = 0.1 + 2.0 * t;
      q[5] = -1.0 + 0.5 * t;
      w.write("TANDEM_ROBOT_STATE", state(t0 + t, q));
    }
    // Poses at 30 Hz from t = 0.013 (inside the robot's span), with faults in between.
    for (int k = 0; k < 50; ++k) {
      const double t = 0.013 + k / 30.0;
      w.write("TANDEM_HUMAN_POSE", pose(t0 + t, t, 2 * t, 3 * t, 1e-4));
      if (k == 10) w.write("TANDEM_HUMAN_POSE", pose(t0 + t, 9, 9, 9));  // same time: skipped
      if (k == 20) w.write("TANDEM_HUMAN_POSE", pose(t0 + t + 0.001, std::nan(""), 0, 0));
      if (k == 30) w.write("TANDEM_HUMAN_POSE", pose(t0 + t + 0.001, 0, 0, 0, -1.0));  // not PSD
      if (k == 40) w.write("OTHER", pose(t0 + t + 0.001, 5, 5, 5));                   // ignored
    }
    // Beyond the robot's span (t > 2 s): dropped from the pairs.
    w.write("TANDEM_HUMAN_POSE", pose(t0 + 2.5, 2.5, 5.0, 7.5));
  }
  ASSERT_TRUE(io::is_lcm_log(path));
  const io::HumanLog h = io::read_human_log(path);
  EXPECT_EQ(h.time.size(), 51);
  EXPECT_EQ(h.skipped_not_after, 1);
  EXPECT_EQ(h.skipped_nonfinite, 1);
  EXPECT_EQ(h.skipped_not_psd, 1);
  EXPECT_DOUBLE_EQ(h.cov[4](1, 1), 1e-4);
  EXPECT_NEAR(h.t0_s, t0 + 0.013, 1e-6);

  io::LcmLogSchema s;
  s.robot_indices = {5, 3};
  s.robot_names = {"j5", "j3"};
  const io::PairedLog p = io::read_paired_log(path, s);
  EXPECT_EQ(p.dropped_outside_robot_span, 1);
  ASSERT_EQ(p.human.samples(), 50);
  EXPECT_EQ(p.robot.dofs, (std::vector<std::string>{"j5", "j3"}));
  double worst = 0;
  for (int i = 0; i < p.human.samples(); ++i) {
    const double t = 0.013 + i / 30.0;  // absolute log time of the pose
    EXPECT_NEAR(p.human.time(i), t - 0.013, 2e-6);
    EXPECT_NEAR(p.human.position(i, 1), 2 * t, 1e-12);
    worst = std::max({worst, std::abs(p.robot.position(i, 0) - (-1.0 + 0.5 * t)),
                      std::abs(p.robot.position(i, 1) - (0.1 + 2.0 * t))});
  }
  EXPECT_LT(worst, 2e-6 * 2.0 + 1e-12);  // utime is rounded to 1 µs; slope ≤ 2
  std::filesystem::remove_all(std::filesystem::path(path).parent_path());
}

TEST(LcmLog, BadMessagesAndSchemasAreRejected) {
  const std::string path = temp_path("bad.lcmlog");
  {
    LogWriter w(path);
    w.write("TANDEM_HUMAN_POSE", pose(1.0, 0, 0, 0));
    w.write("TANDEM_HUMAN_POSE", state(1.1, std::vector<double>(14, 0.0)));  // wrong type
  }
  try {
    io::read_human_log(path);
    FAIL() << "a wrong-type message was accepted";
  } catch (const tandem::Error& e) {
    EXPECT_NE(std::string(e.what()).find("event 1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("wrong_fingerprint"), std::string::npos) << e.what();
  }
  const tandem::test::TempFile csv("x.csv", "t,a\n0,1\n");
  EXPECT_FALSE(io::is_lcm_log(csv.path()));
  EXPECT_THROW(io::read_human_log(csv.path()), tandem::Error);
  io::LcmLogSchema s;
  s.robot_indices = {14};
  s.robot_names = {"x"};
  EXPECT_NE(s.validate().find("[0, 14)"), std::string::npos);
  s.robot_indices = {1, 1};
  s.robot_names = {"a", "b"};
  EXPECT_FALSE(s.validate().empty());
  std::filesystem::remove_all(std::filesystem::path(path).parent_path());
}

// The shipped CSVs of one task turned into LCM logs (poses and robot states at the rows' times):
// the manifest of logs trains the same model as the manifest of CSVs, bit for bit.
TEST(LcmLog, ManifestOfLogsTrainsTheSameModelAsItsCsvs) {
  const io::Manifest csv = io::load_manifest(tandem::test::synthetic_manifest());
  io::Manifest one = csv;
  one.tasks.resize(1);
  one.tasks[0].files.resize(4);
  const auto paired = io::load_task(one, 0);
  const std::string dir = std::filesystem::path(temp_path("m.json")).parent_path().string();
  io::Manifest logs = one;
  logs.path = dir + "/m.json";
  for (size_t f = 0; f < one.tasks[0].files.size(); ++f) {
    const std::string p = dir + "/demo" + std::to_string(f) + ".lcmlog";
    LogWriter w(p);
    const auto& H = paired.human[f];
    const auto& R = paired.robot[f];
    for (int k = 0; k < H.samples(); ++k) {
      std::vector<double> q(14, 0.0);
      for (int j = 0; j < R.n_dof(); ++j) q[static_cast<size_t>(j)] = R.position(k, j);
      w.write("TANDEM_ROBOT_STATE", state(100.0 + H.time(k), q));
      w.write("TANDEM_HUMAN_POSE", pose(100.0 + H.time(k), H.position(k, 0), H.position(k, 1), H.position(k, 2)));
    }
    logs.tasks[0].files[f] = p;
  }
  io::save_manifest(logs, logs.path);
  const io::Manifest back = io::load_manifest(logs.path);
  const auto from_logs = io::load_task(back, 0);
  ASSERT_EQ(from_logs.human.size(), paired.human.size());
  for (size_t f = 0; f < from_logs.human.size(); ++f) {
    ASSERT_EQ(from_logs.human[f].samples(), paired.human[f].samples()) << f;
    // Times on a whole µs: (utime − utime_0) / 1e6 is the double the CSV's decimal gives.
    EXPECT_EQ(from_logs.human[f].time, paired.human[f].time);
    EXPECT_EQ(from_logs.human[f].position, paired.human[f].position);
    EXPECT_LT((from_logs.robot[f].position - paired.robot[f].position).cwiseAbs().maxCoeff(), 1e-12);  // interpolation weights 0/1 to rounding
  }
  model::TrainOptions o = tandem::test::small_train_options();
  o.style = 0;
  const model::TaskModel a = model::train_task("t", paired.human, paired.robot, csv.sampling_period, o);
  const model::TaskModel b = model::train_task("t", from_logs.human, from_logs.robot, csv.sampling_period, o);
  const Eigen::MatrixXd obs = model::resample(paired.human[0], csv.sampling_period);
  const auto fa = model::filter_sequence(a, obs, Eigen::MatrixXd::Zero(3, 3));
  const auto fb = model::filter_sequence(b, obs, Eigen::MatrixXd::Zero(3, 3));
  EXPECT_EQ(fa.mean, fb.mean);  // the same demonstrations give the same model, bit for bit
  EXPECT_EQ(fa.sd, fb.sd);
  std::filesystem::remove_all(dir);
}

// `tandem predict` on an LCM log of a recorded human equals `tandem predict` on its CSV when the
// poses carry no covariance, and differs (wider band) when they do.
TEST(LcmLog, PredictFromALogEqualsPredictFromItsCsv) {
  const std::string dir = std::filesystem::path(temp_path("p.json")).parent_path().string();
  const std::string data = tandem::test::data_dir() + "/synthetic_handover";
  auto run = [](const std::string& a) { return tandem::test::run_cli(a); };
  const std::string m = dir + "/model.json";
  auto r = run("train " + tandem::test::synthetic_manifest() + " -o " + m +
               " --budget-us 300 --max-points 30 --gpmp-grid 30 --restarts 1 --no-recognizer --step-cost fixed");
  ASSERT_EQ(r.code, 0) << r.output;
  const io::Manifest man = io::load_manifest(tandem::test::synthetic_manifest());
  io::Manifest one = man;
  one.tasks.resize(1);
  one.tasks[0].files = {data + "/handover_mid_08.csv", data + "/handover_mid_07.csv"};
  const auto H = io::load_task(one, 0).human[0];
  for (const double var : {0.0, 1e-3}) {
    const std::string log = dir + "/h.lcmlog";
    std::filesystem::remove(log);
    {
      LogWriter w(log);
      for (int k = 0; k < H.samples(); ++k)
        w.write("TANDEM_HUMAN_POSE", pose(50.0 + H.time(k), H.position(k, 0), H.position(k, 1), H.position(k, 2), var));
    }
    r = run("predict " + m + " " + log + " --task handover_mid -o " + dir + "/from_log.csv");
    ASSERT_EQ(r.code, 0) << r.output;
    EXPECT_NE(r.output.find(std::to_string(H.samples()) + " poses from 'TANDEM_HUMAN_POSE'"), std::string::npos) << r.output;
    r = run("predict " + m + " " + data + "/handover_mid_08.csv --time-column t_s --task handover_mid -o " + dir +
            "/from_csv.csv");
    ASSERT_EQ(r.code, 0) << r.output;
    using tandem::test::read_file;
    if (var == 0.0) EXPECT_EQ(read_file(dir + "/from_log.csv"), read_file(dir + "/from_csv.csv"));
    else EXPECT_NE(read_file(dir + "/from_log.csv"), read_file(dir + "/from_csv.csv"));
  }
  std::filesystem::remove_all(dir);
}
