// FilterPredictor's observe() and command() (and the speed bank's and the command smoother's)
// allocate nothing after construction (counted by the replaced allocation functions of
// test/alloc_counter.hpp): predicting through gaps, updating,
// a command before its step's sample, a skipped stale sample and a rejected NaN sample.
#include <gtest/gtest.h>

#include <limits>

#include "alloc_counter.hpp"
#include "model/model_fixture.hpp"
#include "tandem/eval/command_smoother.hpp"
#include "tandem/eval/filter_bank_predictor.hpp"
#include "tandem/eval/filter_predictor.hpp"

using tandem::test::CountScope;

TEST(NoAllocation, FilterPredictorObserveAndCommand) {
  const tandem::model::Bundle& b = tandem::test::small_bundle();
  const int Q = b.joints();
  tandem::eval::FilterPredictor p(b.tasks[0], b.period, Q);
  Eigen::VectorXd mean(Q), sd(Q), y = Eigen::Vector3d(0.9, -0.38, 0.15), var = Eigen::Vector3d::Constant(1e-4);
  Eigen::VectorXd bad = y;
  bad(0) = std::numeric_limits<double>::quiet_NaN();
  p.command(0.0, mean, sd);  // warm up once
  p.reset(0.0);
  std::size_t n = 0;
  {
    CountScope c;
    for (int k = 0; k < 40; ++k) {
      const double t = k * b.period;
      if (k % 7 == 3) p.command(t, mean, sd);  // predicted before its sample arrives
      if (k % 3 == 0) p.observe(t, y, var);
      if (k % 5 == 0) p.observe(t, y, var);    // same step again: skipped
      if (k % 11 == 0) p.observe(t, bad, var); // rejected
      p.command(t, mean, sd);
    }
    n = c.count();
  }
  EXPECT_EQ(n, 0u);
  EXPECT_GT(p.updates(), 10);
  EXPECT_GT(p.skipped(), 0);
  EXPECT_TRUE(mean.allFinite() && sd.allFinite());
}

TEST(NoAllocation, FilterBankProgressiveAndSmootherObserveAndCommand) {
  const tandem::model::Bundle& b = tandem::test::small_bundle();
  const int Q = b.joints();
  tandem::eval::FilterBankPredictor p(b.tasks[0], b.period, Q, b.layout.rate_index(), {0.5, 1.0, 2.0}, {1.0, 1.0, 1.0});
  tandem::eval::FilterPredictor g(b.tasks[0], b.period, Q);
  g.set_progressive(tandem::filter::ProgressiveUpdate{4, 0.5});
  tandem::eval::FilterPredictor h(b.tasks[0], b.period, Q);
  tandem::eval::CommandSmoother s(h, Q, 0.5);
  Eigen::VectorXd mean(Q), sd(Q), y = Eigen::Vector3d(0.9, -0.38, 0.15), var = Eigen::Vector3d::Constant(1e-4);
  p.command(0.0, mean, sd);  // warm up once
  g.command(0.0, mean, sd);
  s.command(0.0, mean, sd);
  p.reset(0.0);
  g.reset(0.0);
  s.reset(0.0);
  std::size_t n = 0;
  {
    CountScope c;
    for (int k = 0; k < 40; ++k) {
      const double t = k * b.period;
      if (k % 7 == 3) p.command(t, mean, sd);
      if (k % 3 == 0) {
        p.observe(t, y, var);
        g.observe(t, y, var);
        s.observe(t, y, var);
      }
      p.command(t, mean, sd);
      g.command(t, mean, sd);
      s.command(t, mean, sd);
    }
    n = c.count();
  }
  EXPECT_EQ(n, 0u);
  EXPECT_GT(p.member(0).updates(), 10);
  EXPECT_GT(g.sub_updates(), g.updates());
  EXPECT_GT(s.offset().norm(), 0.0);
  EXPECT_TRUE(mean.allFinite() && sd.allFinite());
}
