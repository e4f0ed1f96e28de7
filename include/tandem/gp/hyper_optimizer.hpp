#pragma once
/// @file
/// Minimisation of a smooth objective (a negative log marginal likelihood) by L-BFGS (LBFGS++)
/// from several starting points. LBFGS++ throws on a failed line search; this wrapper never
/// does: it keeps the best finite point it evaluated and says whether the optimiser converged.

#include <Eigen/Core>
#include <functional>
#include <vector>

namespace tandem::gp {

/// f(x, grad): returns the value at x and writes ∂f/∂x into grad (same size as x). A
/// non-finite value marks x as infeasible.
using Objective = std::function<double(const Eigen::VectorXd& x, Eigen::VectorXd& grad)>;

struct MinimizeOptions {
  int max_iterations = 200;   ///< per start
  double epsilon_rel = 1e-6;  ///< relative gradient tolerance
};

struct MinimizeResult {
  Eigen::VectorXd x;         ///< best point found over all starts
  double value = 0.0;        ///< objective at x
  int iterations = 0;        ///< L-BFGS iterations, all starts
  int evaluations = 0;       ///< objective evaluations, all starts
  int converged_starts = 0;  ///< starts that met the tolerance without a line-search failure
  bool ok = false;           ///< a finite value was found
};

/// Smooth curb ((v − centre)/width)^p, p even, and its derivative into *dv: negligible while
/// |v − centre| < width, steep beyond (the form of PILCO's hypCurb, math-spec §7).
double curb_penalty(double v, double centre, double width, int p, double* dv);

/// Runs L-BFGS from each start and returns the best point. Deterministic.
MinimizeResult minimize_lbfgs(const Objective& f, const std::vector<Eigen::VectorXd>& starts,
                              const MinimizeOptions& options = {});

}  // namespace tandem::gp
