#include "tandem/model/step_cost.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "tandem/core/error.hpp"

namespace tandem::model {

double StepCostModel::moments_us(int N, int D, int E, bool shared) const {
  const double n = N, d = D, e = E;
  const double flops = shared ? (d + 2 * e + 2) * n * n + 2 * e * n * d + n * d * d + e * d * d * d
                              : e * (e + 1) * (d + 4) * n * n + 2 * e * n * n + e * (e + 1) * n * d * d + e * d * d * d;
  const double exps = shared ? 0.5 * n * n + e * n : 0.5 * e * (e + 1) * n * n + e * n;
  return 1e-3 * (flops * ns_per_flop + exps * ns_per_exp);
}

double StepCostModel::step_us(int n_f, int n_h, int D, int F, int E_f, bool shared) const {
  const double d = D, f = F;
  const double kalman = f * f * f / 3 + 3 * d * f * f + d * d * f + d * d * d / 3;
  return overhead_us + moments_us(n_f, D, E_f < 0 ? D : E_f, shared) + moments_us(n_h, D, F, shared) +
         1e-3 * kalman * ns_per_flop;
}

std::string StepCostModel::validate() const {
  if (!(ns_per_flop > 0 && std::isfinite(ns_per_flop))) return "ns_per_flop must be > 0";
  if (!(ns_per_exp > 0 && std::isfinite(ns_per_exp))) return "ns_per_exp must be > 0";
  if (!(overhead_us >= 0 && std::isfinite(overhead_us))) return "overhead_us must be >= 0";
  return "";
}

namespace {
// Largest N in [0, cap] with moments_us(N) <= budget (monotone in N: bisection).
int largest_fit(const StepCostModel& c, double budget, int D, int E, int cap, bool shared) {
  if (cap <= 0 || c.moments_us(1, D, E, shared) > budget) return 0;
  int lo = 1, hi = cap;
  while (lo < hi) {
    const int mid = lo + (hi - lo + 1) / 2;
    if (c.moments_us(mid, D, E, shared) <= budget) lo = mid; else hi = mid - 1;
  }
  return lo;
}
}  // namespace

PointBudget points_for_budget(const StepCostModel& cost, double budget_us, int D, int F,
                              int pool_f, int pool_h, int max_points, int min_points, int E_f, bool shared) {
  const std::string bad = cost.validate();
  require(bad.empty(), "step cost model: " + bad);
  require(std::isfinite(budget_us) && budget_us > 0, "--budget-us must be a positive number");
  require(D > 0 && F > 0 && max_points >= min_points && min_points >= 1,
          "point budget: invalid dimensions or limits");
  const double fixed = cost.step_us(0, 0, D, F);
  const double half = 0.5 * (budget_us - fixed);
  PointBudget b;
  const int Ef = E_f < 0 ? D : std::max(1, std::min(E_f, D));
  b.n_f = largest_fit(cost, half, D, Ef, std::min(max_points, pool_f), shared);
  b.n_h = largest_fit(cost, half, D, F, std::min(max_points, pool_h), shared);
  const int need_f = std::min(min_points, pool_f), need_h = std::min(min_points, pool_h);
  if (b.n_f < need_f || b.n_h < need_h) {
    std::ostringstream m;
    m << "a step budget of " << budget_us << " us is too small for D = " << D << ", F = " << F
      << ": " << min_points << " points per GP already cost about "
      << cost.step_us(min_points, min_points, D, F, Ef, shared) << " us";
    throw Error(m.str());
  }
  b.estimated_step_us = cost.step_us(b.n_f, b.n_h, D, F, Ef, shared);
  return b;
}

}  // namespace tandem::model
