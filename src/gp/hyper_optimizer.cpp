#include "tandem/gp/hyper_optimizer.hpp"

#include <LBFGS.h>

#include <cmath>
#include <limits>

namespace tandem::gp {

double curb_penalty(double v, double centre, double width, int p, double* dv) {
  const double u = (v - centre) / width;
  *dv = p * std::pow(u, p - 1) / width;
  return std::pow(u, p);
}

MinimizeResult minimize_lbfgs(const Objective& f, const std::vector<Eigen::VectorXd>& starts,
                              const MinimizeOptions& options) {
  MinimizeResult best;
  best.value = std::numeric_limits<double>::infinity();
  for (const Eigen::VectorXd& x0 : starts) {
    // The functor records every finite evaluation, so a throwing line search loses nothing.
    auto tracked = [&](const Eigen::VectorXd& x, Eigen::VectorXd& grad) -> double {
      ++best.evaluations;
      grad.setZero(x.size());
      double v = f(x, grad);
      if (!std::isfinite(v) || !grad.allFinite()) {
        grad.setZero();
        return 1e100;  // pushes the line search back towards the feasible region
      }
      if (v < best.value) {
        best.value = v;
        best.x = x;
        best.ok = true;
      }
      return v;
    };
    LBFGSpp::LBFGSParam<double> param;
    param.max_iterations = options.max_iterations;
    param.epsilon = 0.0;
    param.epsilon_rel = options.epsilon_rel;
    param.max_linesearch = 40;
    param.past = 1;  // also stop when the objective stops decreasing
    param.delta = 1e-10;
    LBFGSpp::LBFGSSolver<double> solver(param);
    Eigen::VectorXd x = x0;
    double fx = 0.0;
    try {
      const int it = solver.minimize(tracked, x, fx);
      best.iterations += it;
      if (it < options.max_iterations) ++best.converged_starts;
    } catch (const std::exception&) {
      // Line-search failure or a degenerate step: the best point so far stands.
    }
  }
  return best;
}

}  // namespace tandem::gp
