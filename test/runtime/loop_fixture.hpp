#pragma once
// A small synthetic one-task bundle for the daemon's tests: the right YuMi arm (7 joints,
// URDF names) moving slowly around the rest configuration, a 3-D "hand" observation that is a
// smooth function of the joints. GPs with fixed hyper-parameters (no training), so building it
// takes microseconds; the validator is the real one on urdf/yumi.urdf.
#include <Eigen/Dense>
#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "tandem/filter/gp_adf.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/runtime/control_loop.hpp"
#include "tandem/transport/daemon_config.hpp"
#include "tandem/validate/validator.hpp"
#include "test_util.hpp"

namespace tandem::test {

inline const std::vector<std::string>& right_arm_joints() {
  static const std::vector<std::string> j = {"yumi_joint_1_r", "yumi_joint_2_r", "yumi_joint_7_r",
                                             "yumi_joint_3_r", "yumi_joint_4_r", "yumi_joint_5_r",
                                             "yumi_joint_6_r"};
  return j;
}

/// The daemon's default rest configuration (DaemonConfig::rest), right arm part.
inline Eigen::VectorXd right_rest() {
  const transport::DaemonConfig c;
  Eigen::VectorXd r(7);
  for (int i = 0; i < 7; ++i) r(i) = c.rest[static_cast<std::size_t>(i)];
  return r;
}

inline std::shared_ptr<const gp::GpModel> loop_gp(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y,
                                                  double ell, double sf, double sn) {
  gp::GpHyper h;
  const auto E = Y.cols(), D = X.cols();
  h.log_ell = Eigen::MatrixXd::Constant(E, D, std::log(ell));
  h.log_sf = Eigen::VectorXd::Constant(E, std::log(sf));
  h.log_sn = Eigen::VectorXd::Constant(E, std::log(sn));
  return std::make_shared<const gp::GpModel>(X, Y, h, Eigen::VectorXd(Y.colwise().mean().transpose()));
}

/// period: the model's step [s]; n: training points per GP.
inline model::Bundle loop_bundle(double period = 0.004, int n = 40, std::uint64_t seed = 11) {
  std::mt19937_64 rng(seed);
  const Eigen::VectorXd rest = right_rest();
  const int D = 7, N = n;
  // States along a slow path from rest, increments of ~1 mrad per step (well under v_max·T).
  Eigen::MatrixXd X(N, D), dX(N, D), H(N, 3);
  for (int i = 0; i < N; ++i) {
    const double s = static_cast<double>(i) / (N - 1);
    for (int d = 0; d < D; ++d) {
      X(i, d) = rest(d) + 0.1 * s * std::sin(1.0 + d) + (i == 0 ? 0.0 : 0.01 * randn(1, 1, rng)(0));
      dX(i, d) = 0.0005 * std::sin(1.0 + d) * (1.0 + 0.1 * std::cos(3.0 * s));
    }
    H(i, 0) = 0.4 + 0.2 * s;
    H(i, 1) = -0.2 + 0.1 * std::sin(2.0 * s);
    H(i, 2) = 0.3 + 0.05 * s;
  }
  model::Bundle b;
  b.human_dofs = {"hand_x", "hand_y", "hand_z"};
  b.robot_dofs = right_arm_joints();
  b.layout.joints = D;  // ξ = q
  b.period = period;
  model::TaskModel t;
  t.label = "handover";
  t.filter = std::make_shared<const filter::GpAdfModel>(loop_gp(X, dX, 0.4, 0.001, 2e-5),
                                                       loop_gp(X, H, 0.4, 0.2, 0.005));
  t.initial_mean = rest;  // the robot starts where the daemon's rest target is
  t.initial_cov = 1e-6 * Eigen::MatrixXd::Identity(D, D);
  t.f_record.nlml.assign(7, 0.0);  // not trained: fixed hyper-parameters
  t.h_record.nlml.assign(3, 0.0);
  t.human_gpmp.resize(3);
  t.robot_gpmp.resize(7);
  t.demonstrations = 1;
  t.mean_duration = N * period;
  b.tasks.push_back(std::move(t));
  b.provenance.tool = "tandem test";
  return b;
}

/// The loop's options for this fixture: the defaults with the innovation gate off. The fixture's
/// GPs are not calibrated to its observations (its human runs the training path faster than f
/// moves, and h's noise is 5 mm, so the normalised innovation grows to ~200 over 60 steps): the
/// gate would turn the later poses away. The gate's own tests (test/filter/test_innovation_gate.cpp,
/// test/filter/test_tracker_users.cpp's battery) give it observations it can explain.
inline runtime::ControlLoopOptions loop_options() {
  runtime::ControlLoopOptions o;
  o.gate_false_alarm = 0.0;
  return o;
}

/// Observations the fixture's h would produce along its training path, resampled to T steps.
inline Eigen::MatrixXd loop_observations(int T) {
  Eigen::MatrixXd obs(T, 3);
  for (int k = 0; k < T; ++k) {
    const double s = static_cast<double>(k) / (T - 1);
    obs(k, 0) = 0.4 + 0.2 * s;
    obs(k, 1) = -0.2 + 0.1 * std::sin(2.0 * s);
    obs(k, 2) = 0.3 + 0.05 * s;
  }
  return obs;
}

/// accel_limit: +Inf switches the acceleration check off (to compare with the offline filter).
inline validate::Validator loop_validator(double period = 0.004, double accel_limit = 40.0) {
  validate::ValidatorConfig vc;
  vc.period = period;
  vc.acceleration_limit = accel_limit;
  const transport::DaemonConfig c;
  vc.rest.assign(c.rest.begin(), c.rest.end());
  return validate::Validator::from_urdf_file(TANDEM_URDF, vc);
}

/// A published target is finite, inside the joint limits and, after `prev`, at most one period's
/// velocity limit away from it.
inline void expect_within_limits(const validate::Validator& v, const runtime::TargetSample& t,
                                 const runtime::TargetSample* prev) {
  for (int i = 0; i < runtime::kYumiJoints; ++i) {
    ASSERT_TRUE(std::isfinite(t.position[i]) && std::isfinite(t.sigma[i]) && std::isfinite(t.velocity[i]));
    ASSERT_GE(t.position[i], v.lower()(i));
    ASSERT_LE(t.position[i], v.upper()(i));
    if (prev != nullptr) {
      ASSERT_LE(std::abs(t.position[i] - prev->position[i]), v.max_velocity()(i) * v.period() * (1 + 1e-12));
    }
  }
}

inline runtime::PoseSample pose_at(const Eigen::MatrixXd& obs, int k, double var = 1e-6) {
  runtime::PoseSample p;
  p.seq = k;
  p.utime = 1000 + 4000 * k;
  for (int i = 0; i < 3; ++i) p.position[i] = obs(k, i);
  for (int i = 0; i < 3; ++i) p.cov[4 * i] = var;
  return p;
}

}  // namespace tandem::test
