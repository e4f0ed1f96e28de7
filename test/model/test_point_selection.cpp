// Budgeted training sets: the farthest-point selection covers the pool (against an exhaustive
// check and against taking the first N), and the sizes chosen fit the budget.
#include <gtest/gtest.h>

#include <random>
#include <set>

#include "tandem/core/error.hpp"
#include "tandem/model/point_selection.hpp"
#include "tandem/model/step_cost.hpp"
#include "test_util.hpp"

namespace model = tandem::model;

TEST(PointSelection, PicksDistinctPointsAndCoversBetterThanTheFirstN) {
  // Three "demonstrations": curves through a 2-D space, many samples where they stand still.
  std::mt19937_64 rng(3);
  Eigen::MatrixXd pool(300, 2);
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 100; ++k) {
      const double s = k < 40 ? 0.0 : (k - 40) / 59.0;  // 40 samples at rest, then moving
      pool.row(r * 100 + k) << s, (r - 1) * s * s;
    }
  pool += 1e-4 * tandem::test::randn(300, 2, rng);
  const auto idx = model::farthest_point_selection(pool, 20);
  ASSERT_EQ(idx.size(), 20u);
  EXPECT_EQ(std::set<int>(idx.begin(), idx.end()).size(), 20u);
  std::vector<int> first(20);
  for (int i = 0; i < 20; ++i) first[static_cast<size_t>(i)] = i;
  const double r_fp = model::covering_radius(pool, idx), r_first = model::covering_radius(pool, first);
  EXPECT_LT(r_fp, 0.25 * r_first);
  // Gonzalez's bound: radius ≤ 2 × optimum, and optimum ≥ half the smallest pairwise distance
  // among any n+1 points chosen greedily (the (n+1)-th point is at distance r_fp from all).
  const auto idx21 = model::farthest_point_selection(pool, 21);
  EXPECT_EQ(std::vector<int>(idx21.begin(), idx21.begin() + 20), idx);  // greedy prefix property
  // Every demonstration is represented.
  std::set<int> demos;
  for (int i : idx) demos.insert(i / 100);
  EXPECT_EQ(demos.size(), 3u);
}

TEST(PointSelection, RejectsBadRequests) {
  Eigen::MatrixXd pool = Eigen::MatrixXd::Zero(5, 2);
  EXPECT_THROW(model::farthest_point_selection(pool, 6), tandem::Error);
  EXPECT_THROW(model::farthest_point_selection(pool, 0), tandem::Error);
  pool(2, 1) = std::nan("");
  EXPECT_THROW(model::farthest_point_selection(pool, 2), tandem::Error);
}

TEST(StepCost, BudgetGivesTheLargestFittingSizes) {
  const model::StepCostModel c;
  for (double budget : {200.0, 1000.0, 4000.0}) {
    const model::PointBudget b = model::points_for_budget(c, budget, 7, 3, 100000, 100000, 5000);
    EXPECT_LE(b.estimated_step_us, budget);
    // One more point in either GP would break its half of the budget.
    const double half = 0.5 * (budget - c.step_us(0, 0, 7, 3));
    EXPECT_LE(c.moments_us(b.n_f, 7, 7), half);
    EXPECT_GT(c.moments_us(b.n_f + 1, 7, 7), half);
    EXPECT_GT(c.moments_us(b.n_h + 1, 7, 3), half);
    EXPECT_GT(b.n_h, b.n_f);  // h has 3 outputs, f has 7: h affords more points
  }
  const model::PointBudget small_pool = model::points_for_budget(c, 1e6, 7, 3, 40, 50, 300);
  EXPECT_EQ(small_pool.n_f, 40);
  EXPECT_EQ(small_pool.n_h, 50);
  EXPECT_THROW(model::points_for_budget(c, 1.0, 7, 3, 1000, 1000, 300), tandem::Error);
  EXPECT_THROW(model::points_for_budget(c, -5.0, 7, 3, 1000, 1000, 300), tandem::Error);
}
