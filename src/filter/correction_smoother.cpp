#include "tandem/filter/correction_smoother.hpp"

#include <cmath>

#include "tandem/core/error.hpp"

namespace tandem::filter {

CorrectionSmoother::CorrectionSmoother(int dofs, double decay) : decay_(decay) {
  require(dofs >= 0, "command smoother: the number of commanded components must be ≥ 0");
  require(std::isfinite(decay) && decay >= 0.0 && decay < 1.0, "command smoother: the decay must be in [0, 1)");
  r_ = Eigen::VectorXd::Zero(dofs);
}

void CorrectionSmoother::correct(const Eigen::Ref<const Eigen::VectorXd>& before,
                                 const Eigen::Ref<const Eigen::VectorXd>& after) {
  r_ += before - after;
  r_ *= decay_;
}

void CorrectionSmoother::apply(double alpha, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd) const {
  if (alpha > 0.0) {
    const double owed = std::pow(decay_, alpha);
    for (Eigen::Index i = 0; i < r_.size(); ++i) {
      const double r = owed * r_(i);
      mean(i) += r;
      sd(i) = std::sqrt(sd(i) * sd(i) + r * r);
    }
  } else {
    mean += r_;
    sd = (sd.array().square() + r_.array().square()).sqrt().matrix();
  }
}

}  // namespace tandem::filter
