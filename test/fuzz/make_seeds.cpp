// Writes the binary seed corpora of the fuzz targets (test/fuzz/<target>/seed_*): one valid
// encoding of each LCM type, a tiny valid model file, and a few filter-step inputs. Run once by
// hand (`make_seeds <dir>`, test/fuzz/README.md); the text seeds (CSV, config) are written by
// hand. Built only with TANDEM_FUZZ.
#include <tandem/daemon_status_t.hpp>
#include <tandem/human_pose_t.hpp>
#include <tandem/joint_target_t.hpp>
#include <tandem/robot_joint_state_t.hpp>
#include <tandem/task_belief_t.hpp>

#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "tandem/model/bundle.hpp"

namespace {

void write(const std::string& path, const std::vector<std::uint8_t>& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  if (!out) { std::fprintf(stderr, "cannot write %s\n", path.c_str()); std::exit(1); }
}

template <class Msg>
void lcm_seed(const std::string& dir, int type, const Msg& m, const char* name) {
  std::vector<std::uint8_t> b(1 + static_cast<size_t>(m.getEncodedSize()));
  b[0] = static_cast<std::uint8_t>(type);
  m.encode(b.data() + 1, 0, m.getEncodedSize());
  write(dir + "/lcm_decode/seed_" + name, b);
}

std::shared_ptr<const tandem::gp::GpModel> gp1(double slope) {
  Eigen::MatrixXd X(3, 1), Y(3, 1);
  X << -0.5, 0.0, 0.5;
  Y = slope * X;
  tandem::gp::GpHyper h{Eigen::MatrixXd::Constant(1, 1, -0.5), Eigen::VectorXd::Constant(1, -1.0),
                        Eigen::VectorXd::Constant(1, -3.0)};
  return std::make_shared<const tandem::gp::GpModel>(X, Y, h, Eigen::VectorXd::Zero(1));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) { std::fprintf(stderr, "usage: make_seeds <test/fuzz>\n"); return 2; }
  const std::string dir = argv[1];

  tandem::human_pose_t pose{};
  pose.utime = 1700000000000000;
  pose.seq = 7;
  pose.source_id = 1;
  pose.position[0] = 0.4; pose.position[1] = -0.1; pose.position[2] = 0.3;
  pose.orientation[0] = 1.0;
  for (int i = 0; i < 3; ++i) pose.position_cov[i][i] = 1e-4;
  lcm_seed(dir, 0, pose, "human_pose");
  tandem::robot_joint_state_t js{};
  js.utime = 1700000000000000; js.seq = 3; js.position[1] = -2.2; js.velocity[0] = 0.1;
  lcm_seed(dir, 1, js, "robot_joint_state");
  tandem::joint_target_t jt{};
  jt.utime = 1700000000004000; jt.seq = 9; jt.pose_seq = 7; jt.pose_utime = pose.utime;
  jt.task_id = 1; jt.mode = 1; jt.position[2] = 2.3; jt.sigma[2] = 0.01; jt.limit_flags[3] = 2; jt.valid = true;
  lcm_seed(dir, 2, jt, "joint_target");
  tandem::task_belief_t tb{};
  tb.utime = 1700000000000000; tb.seq = 1; tb.num_tasks = 2;
  tb.task_names = {"handover_low", "handover_mid"};
  tb.probability = {0.25, 0.75};
  tb.normalised = {0.25, 0.75};
  tb.decision_name = "handover_mid";
  tb.observed_fraction = 0.4;
  tb.decision = 1;
  lcm_seed(dir, 3, tb, "task_belief");
  tandem::daemon_status_t st{};
  st.utime = 1700000000000000; st.seq = 2; st.state = 2; st.state_name = "tracking";
  st.message = "ok"; st.cycles = 250; st.poses_received = 100; st.poses_accepted = 99;
  lcm_seed(dir, 4, st, "daemon_status");

  // A tiny valid model file: one joint, one human coordinate, one task.
  tandem::model::Bundle b;
  b.human_dofs = {"hand_x"};
  b.robot_dofs = {"yumi_joint_1_r"};
  b.layout.joints = 1;  // ξ = q
  b.period = 0.004;
  tandem::model::TaskModel t;
  t.label = "reach";
  t.filter = std::make_shared<const tandem::filter::GpAdfModel>(gp1(-0.05), gp1(0.8));
  t.initial_mean = Eigen::VectorXd::Constant(1, 0.1);
  t.initial_cov = Eigen::MatrixXd::Constant(1, 1, 0.01);
  t.demonstrations = 2;
  t.mean_duration = 1.5;
  t.human_gpmp.resize(1);
  t.robot_gpmp.resize(1);
  t.f_record.pool = 3; t.f_record.selection = "all"; t.f_record.nlml = {-1.0};
  t.h_record.pool = 3; t.h_record.selection = "all"; t.h_record.nlml = {-2.0};
  b.tasks.push_back(t);
  b.provenance.tool = "tandem fuzz seed";
  tandem::model::save_bundle(b, dir + "/model_file/seed_tiny.json");

  // Filter-step inputs: byte-coded (mode 0) and raw doubles (mode 1).
  auto coded = [](double v) { return static_cast<std::uint8_t>(v * 31.0 + 124.0 + 0.5); };
  std::vector<std::uint8_t> f0{0, coded(0.1), coded(-0.2), coded(0.5), coded(0.0), coded(0.0), coded(0.5)};
  for (int k = 0; k < 8; ++k) { f0.push_back(coded(0.1 * k)); f0.push_back(coded(0.03)); }
  write(dir + "/filter_step/seed_coded", f0);
  std::vector<std::uint8_t> f1{0, coded(0.0), coded(0.0), coded(1.0), coded(0.0), coded(0.0), coded(1.0), 255, 0, coded(0.2), 253, coded(0.2), coded(-1.0)};
  write(dir + "/filter_step/seed_specials", f1);
  std::vector<std::uint8_t> f2{1};
  const double raw[] = {0.1, -0.2, 0.5, 0.01, 0.01, 0.4, 0.3, 1e-3, -0.3, 0.0, 0.2, 1e-2};
  for (double v : raw) {
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    f2.insert(f2.end(), p, p + 8);
  }
  write(dir + "/filter_step/seed_raw", f2);
  std::printf("seeds written under %s\n", dir.c_str());
  return 0;
}
