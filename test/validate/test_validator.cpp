// The validator: limits read back, every kind of violation with its flags and counters, both
// policies, DoF-name matching, and a property test (no output outside the limits, ever).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <limits>
#include <random>

#include "tandem/core/error.hpp"
#include "tandem/validate/validator.hpp"

namespace tv = tandem::validate;
using Eigen::VectorXd;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

tv::Validator yumi(tv::ValidatorConfig cfg = {}) { return tv::Validator::from_urdf_file(TANDEM_URDF, std::move(cfg)); }

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const tandem::Error& e) {
    return e.what();
  }
  return "no error";
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// TCP of arm a at q by a KDL solver of the test's own (not the workspace's).
Eigen::Vector3d tcp(const tv::Validator& v, int a, const VectorXd& q) {
  KDL::ChainFkSolverPos_recursive fk(v.arm(a).chain);
  KDL::JntArray jq(7);
  for (unsigned j = 0; j < 7; ++j) jq(j) = q(v.arm_offset(a) + static_cast<int>(j));
  KDL::Frame f;
  fk.JntToCart(jq, f);
  return Eigen::Vector3d(f.p.x(), f.p.y(), f.p.z());
}

}  // namespace

TEST(Validator, DefaultYumiLimitsAreTheUrdfTable) {
  const tv::Validator v = yumi();
  ASSERT_EQ(v.dof(), 14);
  ASSERT_EQ(v.num_arms(), 2);
  const char* axes[] = {"1", "2", "7", "3", "4", "5", "6"};
  const double lo_deg[] = {-168.5, -143.5, -168.5, -123.5, -290, -88, -229};
  const double hi_deg[] = {168.5, 43.5, 168.5, 80, 290, 138, 229};
  const double v_deg[] = {180, 180, 180, 180, 400, 400, 400};
  for (int i = 0; i < 14; ++i) {
    const int k = i % 7;
    EXPECT_EQ(v.joint_names()[static_cast<std::size_t>(i)], std::string("yumi_joint_") + axes[k] + (i < 7 ? "_r" : "_l"));
    EXPECT_DOUBLE_EQ(v.lower()(i), lo_deg[k] * M_PI / 180);
    EXPECT_DOUBLE_EQ(v.upper()(i), hi_deg[k] * M_PI / 180);
    EXPECT_DOUBLE_EQ(v.max_velocity()(i), v_deg[k] * M_PI / 180);
    EXPECT_EQ(v.max_acceleration()(i), 40.0);
  }
  EXPECT_EQ(v.arm_offset(1), 7);
  EXPECT_TRUE(((v.rest() - 0.5 * (v.lower() + v.upper())).array() == 0).all());
}

TEST(Validator, MarginScaleAndOverridesTighten) {
  tv::ValidatorConfig cfg;
  cfg.position_margin = 0.1;
  cfg.velocity_scale = 0.5;
  cfg.acceleration_limit = 10;
  tv::JointOverride o;
  o.joint = "yumi_joint_4_l";
  o.lower = -1.0;
  o.upper = 1.5;
  o.velocity = 1.0;
  o.acceleration = 2.0;
  cfg.overrides = {o};
  const tv::Validator v = yumi(cfg);
  EXPECT_DOUBLE_EQ(v.lower()(0), -168.5 * M_PI / 180 + 0.1);
  EXPECT_DOUBLE_EQ(v.upper()(1), 43.5 * M_PI / 180 - 0.1);
  EXPECT_DOUBLE_EQ(v.max_velocity()(4), 0.5 * 400 * M_PI / 180);
  EXPECT_EQ(v.max_acceleration()(2), 10.0);
  const int i = v.joint_index("yumi_joint_4_l");
  ASSERT_EQ(i, 11);
  EXPECT_EQ(v.lower()(i), -1.0);
  EXPECT_EQ(v.upper()(i), 1.5);
  EXPECT_EQ(v.max_velocity()(i), 1.0);
  EXPECT_EQ(v.max_acceleration()(i), 2.0);
  // The URDF limits themselves are kept as read.
  EXPECT_DOUBLE_EQ(v.urdf_limits()[11].lower, -290 * M_PI / 180);
}

TEST(Validator, RefusesConfigurationsThatWidenOrBreakLimits) {
  tv::JointOverride wide;
  wide.joint = "yumi_joint_2_r";
  wide.upper = 1.0;  // URDF: 43.5° = 0.759 rad
  tv::ValidatorConfig cfg;
  cfg.overrides = {wide};
  EXPECT_TRUE(contains(error_of([&] { yumi(cfg); }), "above the URDF"));
  wide.joint = "no_such_joint";
  cfg.overrides = {wide};
  EXPECT_TRUE(contains(error_of([&] { yumi(cfg); }), "'no_such_joint', which is not a joint"));
  cfg.overrides.clear();
  cfg.position_margin = 2.0;  // joint 2 spans 3.26 rad: nothing left
  EXPECT_TRUE(contains(error_of([&] { yumi(cfg); }), "no room left"));
  cfg.position_margin = 0;
  cfg.period = 0;
  EXPECT_TRUE(contains(error_of([&] { yumi(cfg); }), "period"));
  cfg.period = 0.004;
  cfg.velocity_scale = 1.5;
  EXPECT_TRUE(contains(error_of([&] { yumi(cfg); }), "velocity_scale"));
  cfg.velocity_scale = 1;
  cfg.acceleration_limit = kNaN;
  EXPECT_TRUE(contains(error_of([&] { yumi(cfg); }), "acceleration_limit"));
  cfg.acceleration_limit = 40;
  cfg.rest.assign(14, 0.0);
  cfg.rest[1] = 1.0;  // above joint 2's upper limit
  EXPECT_TRUE(contains(error_of([&] { yumi(cfg); }), "rest value of 'yumi_joint_2_r'"));
  cfg.rest.assign(13, 0.0);
  EXPECT_TRUE(contains(error_of([&] { yumi(cfg); }), "rest has 13 values"));
  cfg.rest.clear();
  cfg.arms[0].box_upper.x() = 0.2;  // the rest TCP of the right arm is further out
  EXPECT_TRUE(contains(error_of([&] { yumi(cfg); }), "outside its workspace box"));
}

TEST(Validator, ModelDofNamesMustBeUrdfJoints) {
  const tv::Validator v = yumi();
  const std::vector<int> idx = v.check_joint_names({"yumi_joint_7_l", "yumi_joint_1_r"});
  EXPECT_EQ(idx, (std::vector<int>{9, 0}));
  const std::string e = error_of([&] { v.check_joint_names({"yumi_joint_1_r", "elbow"}); });
  EXPECT_TRUE(contains(e, "model DoF 'elbow' is not a joint")) << e;
  EXPECT_TRUE(contains(e, "yumi_joint_1_r, yumi_joint_2_r, yumi_joint_7_r")) << e;
  EXPECT_TRUE(contains(error_of([&] { v.check_joint_names({"yumi_joint_1_r", "yumi_joint_1_r"}); }), "appears twice"));
  EXPECT_TRUE(contains(error_of([&] { v.check_joint_names({}); }), "no degree-of-freedom names"));
}

TEST(Validator, ValidTargetPassesUnchanged) {
  const tv::Validator v = yumi();
  tv::ValidatorWorkspace ws(v);
  tv::TargetHistory h(14);
  h.reset_at_rest(v.rest());
  VectorXd t = v.rest();
  t(3) += 0.5 * 40 * 0.004 * 0.004;  // from rest: half the acceleration limit
  const tv::ValidationResult r = tv::validate(v, ws, t, h, tv::Policy::clamp);
  EXPECT_TRUE(r.ok());
  EXPECT_EQ(ws.output, t);
  for (auto f : ws.flags) EXPECT_EQ(f, 0);
  EXPECT_NEAR(ws.velocity(3), 0.5 * 40 * 0.004, 1e-12);
  EXPECT_EQ(ws.counters.targets, 1);
  EXPECT_EQ(ws.counters.passed, 1);
  EXPECT_LT((ws.tcp[0] - tcp(v, 0, t)).norm(), 1e-15);
}

TEST(Validator, PositionViolationClampsOrHolds) {
  const tv::Validator v = yumi();
  tv::ValidatorWorkspace ws(v);
  tv::TargetHistory none(14);
  VectorXd t = v.rest();
  t(3) = 5.0;   // yumi_joint_3_r above 80°
  t(12) = -2.0;  // yumi_joint_5_l below -88°
  tv::ValidationResult r = tv::validate(v, ws, t, none, tv::Policy::clamp);
  EXPECT_EQ(r.action, tv::Action::clamped);
  EXPECT_EQ(r.position, 2);
  EXPECT_EQ(r.velocity + r.acceleration + r.workspace + r.nonfinite, 0);
  EXPECT_EQ(ws.output(3), v.upper()(3));
  EXPECT_EQ(ws.output(12), v.lower()(12));
  EXPECT_EQ(ws.flags[3], tv::flag_position);
  EXPECT_EQ(ws.flags[12], tv::flag_position);
  EXPECT_EQ(ws.flags[4], 0);
  // Hold without history: the rest configuration; with history: the last target.
  r = tv::validate(v, ws, t, none, tv::Policy::hold);
  EXPECT_EQ(r.action, tv::Action::held);
  EXPECT_EQ(ws.output, v.rest());
  tv::TargetHistory h(14);
  VectorXd last = v.rest();
  last(0) = 0.2;
  h.reset_at_rest(last);
  t = last;
  t(3) = 5.0;
  r = tv::validate(v, ws, t, h, tv::Policy::hold);
  EXPECT_EQ(r.action, tv::Action::held);
  EXPECT_EQ(ws.output, last);
  EXPECT_EQ(ws.velocity, VectorXd::Zero(14));
  EXPECT_EQ(ws.flags[3] & tv::flag_position, tv::flag_position);
  EXPECT_EQ(ws.counters.targets, 3);
  EXPECT_EQ(ws.counters.position, 3);
  EXPECT_EQ(ws.counters.clamped, 1);
  EXPECT_EQ(ws.counters.held, 2);
}

TEST(Validator, VelocityViolationClampsToOneCycleStep) {
  tv::ValidatorConfig cfg;
  cfg.acceleration_limit = kInf;  // isolate the velocity limit
  const tv::Validator v = yumi(cfg);
  tv::ValidatorWorkspace ws(v);
  tv::TargetHistory h(14);
  h.reset_at_rest(v.rest());
  VectorXd t = v.rest();
  const double step_small = 3.141592653589793 * 0.004, step_wrist = 6.981317007977318 * 0.004;  // 0.72°, 1.6°
  t(2) += 3 * step_small;
  t(11) -= 2 * step_wrist + 1e-9;  // yumi_joint_4_l
  t(5) += 0.99 * step_wrist;      // inside the limit
  const tv::ValidationResult r = tv::validate(v, ws, t, h, tv::Policy::clamp);
  EXPECT_EQ(r.action, tv::Action::clamped);
  EXPECT_EQ(r.velocity, 2);
  EXPECT_EQ(r.position + r.acceleration + r.workspace + r.nonfinite, 0);
  EXPECT_NEAR(ws.output(2), v.rest()(2) + step_small, 1e-15);
  EXPECT_NEAR(ws.output(11), v.rest()(11) - step_wrist, 1e-15);
  EXPECT_EQ(ws.output(5), t(5));
  EXPECT_NEAR(ws.velocity(2), 3.141592653589793, 1e-9);
  EXPECT_EQ(ws.flags[2], tv::flag_velocity);
  EXPECT_EQ(ws.flags[11], tv::flag_velocity);
  EXPECT_EQ(ws.flags[5], 0);
  EXPECT_EQ(ws.counters.velocity, 1);
}

TEST(Validator, AccelerationViolationClampsAroundTheExtrapolation) {
  const tv::Validator v = yumi();  // a_max 40 rad/s², T = 4 ms → 6.4e-4 rad per cycle²
  tv::ValidatorWorkspace ws(v);
  tv::TargetHistory h(14);
  const double d = 0.005;  // 1.25 rad/s
  VectorXd q = v.rest();
  h.push(q);
  q(4) += d;
  h.push(q);
  VectorXd t = q;
  t(4) += d + 1e-3;  // change of step 1e-3 > 6.4e-4
  tandem::validate::ValidationResult r = tv::validate(v, ws, t, h, tv::Policy::clamp);
  EXPECT_EQ(r.action, tv::Action::clamped);
  EXPECT_EQ(r.acceleration, 1);
  EXPECT_EQ(r.position + r.velocity + r.workspace + r.nonfinite + r.acceleration_unmet, 0);
  EXPECT_NEAR(ws.output(4), q(4) + d + 40 * 0.004 * 0.004, 1e-15);
  EXPECT_EQ(ws.flags[4], tv::flag_acceleration);
  EXPECT_EQ(ws.counters.acceleration, 1);
  // From rest, a full-speed step is an acceleration of v_max/T = 785 rad/s²: clamped to 6.4e-4.
  h.reset_at_rest(v.rest());
  t = v.rest();
  t(0) += 0.01;
  r = tv::validate(v, ws, t, h, tv::Policy::clamp);
  EXPECT_EQ(r.acceleration, 1);
  EXPECT_NEAR(ws.output(0) - v.rest()(0), 6.4e-4, 1e-15);
}

TEST(Validator, AccelerationYieldsToPositionWhenBrakingIsTooLate) {
  const tv::Validator v = yumi();
  tv::ValidatorWorkspace ws(v);
  tv::TargetHistory h(14);
  const double d = v.max_velocity()(3) * 0.004;  // full speed towards the upper limit of joint 3_r
  VectorXd q = v.rest();
  q(3) = v.upper()(3) - 1e-4 - d;
  h.push(q);
  q(3) += d;
  h.push(q);
  VectorXd t = q;
  t(3) += d;  // keeps going: over the position limit, at constant velocity
  const tv::ValidationResult r = tv::validate(v, ws, t, h, tv::Policy::clamp);
  EXPECT_EQ(r.action, tv::Action::clamped);
  EXPECT_EQ(r.position, 1);
  EXPECT_EQ(r.velocity, 1);  // too fast to stop before the limit (the braking-distance bound)
  EXPECT_EQ(r.acceleration, 0);
  EXPECT_EQ(r.acceleration_unmet, 1);  // stopping within 1e-4 rad needs far more than 40 rad/s²
  // The step that can still stop before the limit: u (√(1 + 2D/u) − 1), u = a_max T², D = 1e-4.
  const double u = 40 * 0.004 * 0.004;
  EXPECT_NEAR(ws.output(3), q(3) + u * (std::sqrt(1 + 2e-4 / u) - 1), 1e-15);
  EXPECT_LE(ws.output(3), v.upper()(3));
  EXPECT_EQ(ws.counters.acceleration_unmet, 1);
}

// A joint at full speed whose targets run on past its upper limit (a far-off belief) brakes
// before the limit within a_max and comes to rest at it: the braking-distance bound on the step
// (d ≤ u (√(1 + 2D/u) − 1)) against the closed-form stopping distance v²/(2a) of the limit.
TEST(Validator, FullSpeedIntoALimitBrakesWithinTheAccelerationLimit) {
  const tv::Validator v = yumi();
  tv::ValidatorWorkspace ws(v);
  tv::TargetHistory h(14);
  const double T = v.period(), a = v.max_acceleration()(3), u = a * T * T, d = v.max_velocity()(3) * T;
  VectorXd q = v.rest();
  q(3) = v.upper()(3) - 1.0;  // 1 rad from the limit, more than the stopping distance v²/(2a)
  ASSERT_GT(1.0, d * d / (2 * u) + d);
  h.push(q);
  q(3) += d;
  h.push(q);
  double first_brake = 0;
  int unmet = 0;
  for (int k = 0; k < 3000; ++k) {
    VectorXd t = h.last();
    t(3) += d;  // full speed on, past the limit
    const tv::ValidationResult r = tv::validate(v, ws, t, h, tv::Policy::clamp);
    unmet += r.acceleration_unmet;
    const double step = ws.output(3) - h.last()(3), prev = h.last()(3) - h.before_last()(3);
    ASSERT_LE(ws.output(3), v.upper()(3)) << k;
    ASSERT_LE(std::abs(step - prev), u * (1 + 1e-9)) << k;  // |acceleration| ≤ a_max
    if (first_brake == 0 && step < prev - 1e-12) first_brake = v.upper()(3) - h.last()(3);
    h.push(ws.output);
  }
  EXPECT_EQ(unmet, 0);
  // It starts braking about v²/(2a) + v T before the limit (the bound's stopping sum over-counts
  // by at most d/2 + u) and ends at rest within 1e-6 rad of the limit.
  EXPECT_GT(first_brake, d * d / (2 * u));
  EXPECT_LT(first_brake, d * d / (2 * u) + 2 * d + u);
  EXPECT_NEAR(h.last()(3), v.upper()(3), 1e-6);
  EXPECT_LT(std::abs(h.last()(3) - h.before_last()(3)), 1e-6);
}

TEST(Validator, WorkspaceViolationHoldsUnderBothPolicies) {
  tv::ValidatorConfig cfg;
  const tv::Validator base = yumi();
  const Eigen::Vector3d p = tcp(base, 0, base.rest());
  cfg.arms[0].box_lower = p - Eigen::Vector3d::Constant(0.02);
  cfg.arms[0].box_upper = p + Eigen::Vector3d::Constant(0.02);
  const tv::Validator v = yumi(cfg);
  tv::ValidatorWorkspace ws(v);
  tv::TargetHistory none(14);
  VectorXd t = v.rest();
  t(0) += 0.5;  // shoulder turn
  ASSERT_GT((tcp(v, 0, t) - p).cwiseAbs().maxCoeff(), 0.02);
  for (tv::Policy pol : {tv::Policy::clamp, tv::Policy::hold}) {
    const tv::ValidationResult r = tv::validate(v, ws, t, none, pol);
    EXPECT_EQ(r.action, tv::Action::held);
    EXPECT_EQ(r.workspace, 1);
    EXPECT_EQ(r.position + r.velocity + r.acceleration + r.nonfinite, 0);
    EXPECT_EQ(ws.output, v.rest());
    for (int j = 0; j < 14; ++j) EXPECT_EQ(ws.flags[static_cast<std::size_t>(j)], j < 7 ? tv::flag_workspace : 0) << j;
    EXPECT_LT((ws.tcp[0] - tcp(v, 0, t)).norm(), 1e-12);
  }
  EXPECT_EQ(ws.counters.workspace, 2);
  EXPECT_EQ(ws.counters.held, 2);
  // The same target under the default box passes.
  tv::ValidatorWorkspace ws0(base);
  EXPECT_TRUE(tv::validate(base, ws0, t, none, tv::Policy::clamp).ok());
}

TEST(Validator, NonFiniteIsAlwaysHeld) {
  const tv::Validator v = yumi();
  tv::ValidatorWorkspace ws(v);
  tv::TargetHistory h(14);
  VectorXd last = v.rest();
  last(8) += 0.1;
  h.reset_at_rest(last);
  for (double bad : {kNaN, kInf, -kInf})
    for (tv::Policy pol : {tv::Policy::clamp, tv::Policy::hold}) {
      VectorXd t = last;
      t(5) = bad;
      t(3) = 100;  // also out of limits
      const tv::ValidationResult r = tv::validate(v, ws, t, h, pol);
      EXPECT_EQ(r.action, tv::Action::held);
      EXPECT_EQ(r.nonfinite, 1);
      EXPECT_EQ(r.position, 1);
      EXPECT_EQ(ws.output, last);
      EXPECT_EQ(ws.flags[5], tv::flag_nonfinite);
    }
  EXPECT_EQ(ws.counters.nonfinite, 6);
  EXPECT_EQ(ws.counters.held, 6);
  // A history with NaN in it is no history: the rest configuration is held.
  VectorXd broken = last;
  broken(0) = kNaN;
  h.reset_at_rest(broken);
  VectorXd t = last;
  t(1) = kNaN;
  tv::validate(v, ws, t, h, tv::Policy::clamp);
  EXPECT_EQ(ws.output, v.rest());
  EXPECT_TRUE(ws.velocity.isZero(0));
}

TEST(Validator, WrongSizesThrow) {
  const tv::Validator v = yumi();
  tv::ValidatorWorkspace ws(v);
  tv::TargetHistory h(14), h7(7);
  EXPECT_THROW(tv::validate(v, ws, VectorXd::Zero(7), h, tv::Policy::clamp), tandem::Error);
  EXPECT_THROW(tv::validate(v, ws, v.rest(), h7, tv::Policy::clamp), tandem::Error);
  EXPECT_THROW(h.push(VectorXd::Zero(3)), tandem::Error);
  tv::ValidatorConfig one;
  one.arms.resize(1);
  const tv::Validator v1 = yumi(one);
  EXPECT_EQ(v1.dof(), 7);
  EXPECT_FALSE(ws.fits(v1));
  tv::TargetHistory h1(7);
  EXPECT_THROW(tv::validate(v1, ws, VectorXd::Zero(7), h1, tv::Policy::clamp), tandem::Error);
}

// 10⁴ random targets, fed back as a running history: mostly small steps, some wide, huge,
// at the bounds or non-finite. The output is checked against the effective limits here, with
// a FK of the test's own for the workspace.
TEST(Validator, PropertyNoOutputOutsideTheLimitsEver) {
  tv::ValidatorConfig cfg;
  cfg.position_margin = 0.05;
  const tv::Validator v = yumi(cfg);
  tv::ValidatorWorkspace ws(v);
  tv::TargetHistory h(14);
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 1);
  const double T = v.period();
  const double specials[] = {kNaN, kInf, -kInf, 1e300, -1e300, std::numeric_limits<double>::max(),
                             std::numeric_limits<double>::denorm_min(), -0.0};
  int held = 0, clamped = 0, passed = 0, unmet = 0;
  for (int k = 0; k < 10000; ++k) {
    if (k % 500 == 0) h.clear();
    const VectorXd base = h.size() > 0 ? h.last() : v.rest();
    VectorXd t(14);
    const double kind = u(rng);
    for (int i = 0; i < 14; ++i) {
      if (kind < 0.5)
        t(i) = base(i) + 2e-4 * g(rng);  // small steps
      else if (kind < 0.7)
        t(i) = v.lower()(i) + (v.upper()(i) - v.lower()(i)) * (1.4 * u(rng) - 0.2);  // wide
      else if (kind < 0.8)
        t(i) = u(rng) < 0.5 ? v.lower()(i) : v.upper()(i);  // at the bounds
      else if (kind < 0.9)
        t(i) = 1e6 * g(rng);  // huge
      else
        t(i) = u(rng) < 0.2 ? specials[static_cast<std::size_t>(u(rng) * 8) % 8] : base(i);
    }
    const tv::Policy pol = u(rng) < 0.5 ? tv::Policy::clamp : tv::Policy::hold;
    const tv::ValidationResult r = tv::validate(v, ws, t, h, pol);
    const VectorXd& out = ws.output;
    ASSERT_TRUE(out.allFinite()) << k;
    ASSERT_TRUE((out.array() >= v.lower().array()).all() && (out.array() <= v.upper().array()).all()) << k;
    // From a history of its own outputs the validator never has to brake harder than a_max
    // (the braking-distance bound): no acceleration yields to position.
    ASSERT_EQ(r.acceleration_unmet, 0) << k;
    if (h.size() >= 1) {
      const VectorXd step = (out - h.last()).cwiseAbs();
      ASSERT_TRUE((step.array() <= v.max_velocity().array() * T * (1 + 1e-12) + 1e-15).all()) << k;
      if (h.size() == 2 && r.action != tv::Action::held && r.acceleration_unmet == 0) {
        const VectorXd acc = (out - 2 * h.last() + h.before_last()).cwiseAbs();
        ASSERT_TRUE((acc.array() <= v.max_acceleration().array() * T * T * (1 + 1e-9) + 1e-15).all()) << k;
      }
    }
    if (r.action != tv::Action::held)
      for (int a = 0; a < 2; ++a) {
        const Eigen::Vector3d p = tcp(v, a, out);
        const auto& ac = v.config().arms[static_cast<std::size_t>(a)];
        ASSERT_TRUE((p.array() >= ac.box_lower.array()).all() && (p.array() <= ac.box_upper.array()).all()) << k;
      }
    if (r.action == tv::Action::passed) {
      ASSERT_EQ(out, t) << k;
    }
    if (r.nonfinite > 0) {
      ASSERT_EQ(r.action, tv::Action::held) << k;
    }
    held += r.action == tv::Action::held;
    clamped += r.action == tv::Action::clamped;
    passed += r.action == tv::Action::passed;
    unmet += r.acceleration_unmet > 0;
    h.push(out);
  }
  std::printf("10^4 random targets: %d passed, %d clamped, %d held, %d with acceleration yielding to position\n",
              passed, clamped, held, unmet);
  EXPECT_EQ(ws.counters.targets, 10000);
  EXPECT_EQ(ws.counters.passed + ws.counters.clamped + ws.counters.held, 10000);
  EXPECT_GT(passed, 1000);  // every branch was exercised
  EXPECT_GT(clamped, 1000);
  EXPECT_GT(held, 1000);
}
