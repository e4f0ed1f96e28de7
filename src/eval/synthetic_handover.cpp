#include "tandem/eval/synthetic_handover.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include "tandem/core/error.hpp"
#include "tandem/io/manifest.hpp"

namespace tandem::eval {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double deg(double d) { return d * kPi / 180.0; }

double min_jerk(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
}

struct TaskShape {
  Eigen::Vector3d meet;         // nominal meeting point in yumi_body [m]
  Eigen::Vector3d spread;       // half-widths of the meeting-point box [m]
  std::array<double, 7> q_meet; // meeting pose at the nominal point [rad]
};

const std::array<double, 7> kRest = {deg(0), deg(-130), deg(135), deg(30), deg(0), deg(40), deg(0)};

// Joint offsets per metre of meeting-point offset (rows: joints, chain order; cols: x, y, z).
Eigen::Matrix<double, 7, 3> sensitivity() {
  Eigen::Matrix<double, 7, 3> J;
  J << 0.0, -1.5, 0.0,   // yumi_joint_1_r: swing towards the hand's side
      1.2, 0.0, 0.8,     // yumi_joint_2_r: reach out and up
      0.0, 0.8, 0.0,     // yumi_joint_7_r
      -1.0, 0.0, -0.6,   // yumi_joint_3_r: elbow opens with distance
      0.0, 0.5, 0.3,     // yumi_joint_4_r
      0.5, 0.0, -0.8,    // yumi_joint_5_r: wrist pitch follows height
      0.0, 0.3, 0.0;     // yumi_joint_6_r
  return J;
}

TaskShape shape(int task) {
  if (task == 0)
    return {Eigen::Vector3d(0.45, -0.25, 0.25), Eigen::Vector3d(0.06, 0.08, 0.05),
            {deg(40), deg(-70), deg(110), deg(10), deg(-30), deg(45), deg(20)}};
  return {Eigen::Vector3d(0.50, -0.15, 0.05), Eigen::Vector3d(0.06, 0.08, 0.04),
          {deg(25), deg(-45), deg(95), deg(-15), deg(-20), deg(70), deg(0)}};
}

}  // namespace

const std::vector<std::string>& synthetic_handover_tasks() {
  static const std::vector<std::string> t = {"handover_mid", "handover_low"};
  return t;
}
const std::array<std::string, 7>& yumi_right_arm_joints() {
  static const std::array<std::string, 7> n = {"yumi_joint_1_r", "yumi_joint_2_r", "yumi_joint_7_r",
                                               "yumi_joint_3_r", "yumi_joint_4_r", "yumi_joint_5_r",
                                               "yumi_joint_6_r"};
  return n;
}
const std::array<double, 7>& yumi_right_arm_lower() {
  static const std::array<double, 7> l = {-2.940879789610445, -2.504547476611863, -2.940879789610445,
                                          -2.155481626212997, -5.061454830783555, -1.53588974175501,
                                          -3.9968039870670142};
  return l;
}
const std::array<double, 7>& yumi_right_arm_upper() {
  static const std::array<double, 7> u = {2.940879789610445, 0.7592182246175333, 2.940879789610445,
                                          1.3962634015954636, 5.061454830783555, 2.4085543677521746,
                                          3.9968039870670142};
  return u;
}

std::string SyntheticHandoverOptions::validate() const {
  if (demos_per_task < 2 || demos_per_task > 1000) return "demos per task must be in [2, 1000]";
  if (!(period >= 0.001 && period <= 0.5)) return "period must be in [0.001, 0.5] s";
  if (!(hand_noise_sd >= 0 && hand_noise_sd <= 0.05)) return "hand noise must be in [0, 0.05] m";
  return "";
}

std::vector<SyntheticDemo> generate_synthetic_handover(const SyntheticHandoverOptions& o) {
  require(o.validate().empty(), "synthetic hand-over: " + o.validate());
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  std::normal_distribution<double> N(0.0, 1.0);
  const auto J = sensitivity();
  const auto& lo = yumi_right_arm_lower();
  const auto& hi = yumi_right_arm_upper();
  std::vector<SyntheticDemo> out;
  for (int task = 0; task < 2; ++task) {
    const TaskShape ts = shape(task);
    for (int r = 0; r < o.demos_per_task; ++r) {
      SyntheticDemo d;
      d.task = synthetic_handover_tasks()[static_cast<size_t>(task)];
      // Meeting point, start point, path bulge, timing.
      // Draws in named order: the order of a call's arguments is unspecified (g++ evaluates them
      // right to left, clang left to right); z, y, x is the order the shipped files were made in.
      const auto draw3 = [&](Eigen::Vector3d& v) {
        v.z() = U(rng);
        v.y() = U(rng);
        v.x() = U(rng);
      };
      Eigen::Vector3d u_meet, u_start, side;
      draw3(u_meet);
      const Eigen::Vector3d meet = ts.meet + ts.spread.cwiseProduct(u_meet);
      draw3(u_start);
      const Eigen::Vector3d start(0.95 + 0.05 * u_start.x(), -0.30 + 0.10 * u_start.y(), 0.10 + 0.08 * u_start.z());
      draw3(side);
      const Eigen::Vector3d axis = (meet - start).normalized();
      side -= side.dot(axis) * axis;
      side = side.norm() > 1e-9 ? side.normalized() : Eigen::Vector3d(0, 0, 1);
      const double bulge = 0.08 * (0.5 + 0.5 * U(rng));  // 0 … 0.08 m sideways
      const double warp = 0.5 * U(rng);                  // uneven speed: |warp| < 1 keeps it monotone
      const double t_wait = 0.2 + 0.15 * (0.5 + 0.5 * U(rng));
      const double t_move = 2.9 + 0.5 * U(rng);          // 2.4 … 3.4 s
      const double t_hold = 0.6;
      const int T = static_cast<int>(std::floor((t_wait + t_move + t_hold) / o.period)) + 1;
      // Meeting pose: linear in the meeting point, kept 5 % inside the limits.
      std::array<double, 7> q_meet{};
      const Eigen::Matrix<double, 7, 1> dq = J * (meet - ts.meet);
      for (int j = 0; j < 7; ++j) {
        const double m = 0.05 * (hi[static_cast<size_t>(j)] - lo[static_cast<size_t>(j)]);
        q_meet[static_cast<size_t>(j)] = std::clamp(ts.q_meet[static_cast<size_t>(j)] + dq(j),
                                                    lo[static_cast<size_t>(j)] + m, hi[static_cast<size_t>(j)] - m);
      }
      d.time.resize(T);
      d.hand.resize(T, 3);
      d.joints.resize(T, 7);
      for (int k = 0; k < T; ++k) {
        const double t = k * o.period;
        const double tau = std::clamp((t - t_wait) / t_move, 0.0, 1.0);
        const double w = tau + warp * std::sin(2.0 * kPi * tau) / (2.0 * kPi);
        const double s = min_jerk(w);  // hand progress along its path
        const Eigen::Vector3d p = start + s * (meet - start) + bulge * std::sin(kPi * s) * side;
        const double u = min_jerk((s - 0.1) / 0.85);  // arm progress follows the hand's
        d.time(k) = t;
        for (int c = 0; c < 3; ++c) d.hand(k, c) = p(c) + o.hand_noise_sd * N(rng);
        for (int j = 0; j < 7; ++j)
          d.joints(k, j) = kRest[static_cast<size_t>(j)] + u * (q_meet[static_cast<size_t>(j)] - kRest[static_cast<size_t>(j)]);
      }
      out.push_back(std::move(d));
    }
  }
  return out;
}

std::string write_synthetic_handover(const std::vector<SyntheticDemo>& demos,
                                     const SyntheticHandoverOptions& o, const std::string& folder) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(folder, ec);
  require(!ec, "cannot create '" + folder + "': " + ec.message());
  io::Manifest m;
  m.human_columns = {"hand_x", "hand_y", "hand_z"};
  m.human_names = m.human_columns;
  m.robot_columns.assign(yumi_right_arm_joints().begin(), yumi_right_arm_joints().end());
  m.robot_names = m.robot_columns;
  m.time_column = "t_s";
  m.sampling_period = o.period;
  std::vector<int> count(2, 0);
  for (const auto& t : synthetic_handover_tasks()) m.tasks.push_back({t, {}});
  for (const auto& d : demos) {
    const size_t ti = d.task == synthetic_handover_tasks()[0] ? 0 : 1;
    char name[96];
    std::snprintf(name, sizeof name, "%s_%02d.csv", d.task.c_str(), ++count[ti]);
    const std::string path = (fs::path(folder) / name).string();
    std::ofstream f(path);
    require(static_cast<bool>(f), "cannot write '" + path + "'");
    f << "t_s,hand_x,hand_y,hand_z";
    for (const auto& j : yumi_right_arm_joints()) f << "," << j;
    f << "\n";
    char buf[64];
    for (Eigen::Index k = 0; k < d.time.size(); ++k) {
      std::snprintf(buf, sizeof buf, "%.3f", d.time(k));
      f << buf;
      for (int c = 0; c < 3; ++c) {
        std::snprintf(buf, sizeof buf, ",%.5f", d.hand(k, c));
        f << buf;
      }
      for (int j = 0; j < 7; ++j) {
        std::snprintf(buf, sizeof buf, ",%.6f", d.joints(k, j));
        f << buf;
      }
      f << "\n";
    }
    require(static_cast<bool>(f), "error while writing '" + path + "'");
    m.tasks[ti].files.push_back(path);
  }
  const std::string mp = (fs::path(folder) / "manifest.json").string();
  io::save_manifest(m, mp);
  return mp;
}

}  // namespace tandem::eval
