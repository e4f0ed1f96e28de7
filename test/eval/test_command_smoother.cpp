// The command smoother (eval::CommandSmoother): against the closed form of its geometric
// hand-over for a scripted method whose command jumps at observations, and through the online
// harness, where the largest commanded step of a jumping method falls as the closed form says.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "tandem/core/error.hpp"
#include "tandem/eval/command_smoother.hpp"

using namespace tandem;
using namespace tandem::eval;

namespace {

// A method whose command is a ramp 0.01 t per DoF plus a level that every accepted observation
// sets to the observed value; sd 0.2. Its command for t does not depend on being asked twice.
class Jumper : public OnlinePredictor {
 public:
  std::string name() const override { return "jumper"; }
  void reset(double) override { level_ = Eigen::Vector2d::Zero(); }
  bool observe(double, const Eigen::Ref<const Eigen::VectorXd>& y, const Eigen::Ref<const Eigen::VectorXd>&) override {
    level_ = y;
    return true;
  }
  void command(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd) override {
    mean = level_.array() + 0.01 * t;
    sd.setConstant(0.2);
  }

 private:
  Eigen::Vector2d level_ = Eigen::Vector2d::Zero();
};

// A method that needs the whole episode (as the true-phase reference does): its level starts at
// the episode's first human sample, which reset(duration) alone cannot give.
class EpisodeReader : public Jumper {
 public:
  void reset(double) override { started_from_episode = false; }
  void reset_episode(const Episode& e) override {
    reset(e.duration());
    started_from_episode = e.samples() > 0;
  }
  bool started_from_episode = false;
};

}  // namespace

// The smoother passes the whole episode on to the method it wraps (run_online calls
// reset_episode), and starts over itself.
TEST(CommandSmoother, ForwardsTheEpisodeToTheMethod) {
  EpisodeReader m;
  CommandSmoother s(m, 2, 0.5);
  Episode e;
  e.time = Eigen::VectorXd::LinSpaced(5, 0.0, 0.4);
  s.reset_episode(e);
  EXPECT_TRUE(m.started_from_episode);
  s.reset(1.0);
  EXPECT_FALSE(m.started_from_episode);
  EXPECT_EQ(s.offset().norm(), 0.0);
}

TEST(CommandSmoother, HandsACorrectionOverGeometrically) {
  Jumper j;
  const double g = 0.5;
  CommandSmoother s(j, 2, g);
  EXPECT_EQ(s.name(), "jumper + command smoother (option)");
  s.reset(1.0);
  Eigen::VectorXd m(2), sd(2);
  const Eigen::Vector2d jump(0.3, -0.1), zero = Eigen::Vector2d::Zero();
  for (int k = 0; k < 12; ++k) {
    const double t = k;
    if (k == 3) s.observe(t, jump, zero);
    if (k == 8) s.observe(t, zero, zero);  // and back
    s.command(t, m, sd);
    // Closed form: r_k = −γ^(k−2) Δ for k ≥ 3, then −γ^(k−7)(−Δ) added from k = 8.
    Eigen::Vector2d r = Eigen::Vector2d::Zero();
    if (k >= 3) r -= std::pow(g, k - 2) * jump;
    if (k >= 8) r += std::pow(g, k - 7) * jump;
    const Eigen::Vector2d level = k >= 3 && k < 8 ? jump : zero;
    for (int i = 0; i < 2; ++i) {
      EXPECT_NEAR(m(i), level(i) + 0.01 * t + r(i), 1e-15) << "step " << k;
      EXPECT_NEAR(sd(i), std::sqrt(0.04 + r(i) * r(i)), 1e-15) << "step " << k;
    }
    EXPECT_NEAR((s.offset() - r).norm(), 0.0, 1e-15);
  }
}

TEST(CommandSmoother, ZeroDecayIsTheMethodAndBadArgumentsThrow) {
  Jumper j, ref;
  CommandSmoother s(j, 2, 0.0);
  s.reset(1.0);
  ref.reset(1.0);
  Eigen::VectorXd a(2), sa(2), b(2), sb(2);
  const Eigen::Vector2d zero = Eigen::Vector2d::Zero();
  for (int k = 0; k < 6; ++k) {
    const Eigen::Vector2d y(0.1 * k, -0.05 * k * k);
    if (k % 2 == 0) {
      s.observe(k, y, zero);
      ref.observe(k, y, zero);
    }
    s.command(k, a, sa);
    ref.command(k, b, sb);
    EXPECT_EQ(a, b);
    EXPECT_EQ(sa, sb);
  }
  EXPECT_THROW(CommandSmoother(j, 2, 1.0), Error);
  EXPECT_THROW(CommandSmoother(j, 2, -0.1), Error);
  EXPECT_THROW(CommandSmoother(j, 2, std::nan("")), Error);
  EXPECT_THROW(CommandSmoother(j, 0, 0.5), Error);
}

TEST(CommandSmoother, TheHarnessSeesTheLargestStepShrinkByOneMinusTheDecay) {
  // A level jump of 0.4 at every 10th sample, a ramp between: the method's largest step is the
  // jump plus one ramp step, the smoothed one (1 − γ) of it plus the ramp step (the offsets of
  // earlier jumps have decayed below 1e-3 of it by then: γ^10).
  Episode e;
  const int T = 50;
  e.source = "scripted";
  e.time = Eigen::VectorXd::LinSpaced(T, 0.0, T - 1.0);
  e.human = Eigen::MatrixXd::Zero(T, 2);
  for (int k = 0; k < T; ++k) e.human.row(k).setConstant(0.4 * (k / 10));
  e.robot = e.human;
  Jumper j;
  OnlineProtocol p;
  p.stride = 10;
  const OnlineMetrics raw = run_online(j, {e}, p);
  CommandSmoother s(j, 2, 0.5);
  const OnlineMetrics smooth = run_online(s, {e}, p);
  const double ramp = 0.01 * std::sqrt(2.0), jump = 0.4 * std::sqrt(2.0);
  EXPECT_NEAR(raw.max_jump, jump + ramp, 1e-12);
  EXPECT_NEAR(smooth.max_jump, 0.5 * jump + ramp, 2e-3 * jump);
  EXPECT_LT(smooth.max_jump, 0.6 * raw.max_jump);
}
