#include "tandem/gp/jitter_cholesky.hpp"

#include <cmath>

namespace tandem::gp {

double JitterCholesky::log_det() const {
  return 2.0 * llt.matrixLLT().diagonal().array().log().sum();
}

JitterCholesky jitter_cholesky(const Eigen::MatrixXd& A) {
  JitterCholesky out;
  if (!A.allFinite()) return out;
  const double scale = A.diagonal().mean();
  static constexpr double kLadder[] = {0.0, 1e-10, 1e-9, 1e-8, 1e-7, 1e-6};
  Eigen::MatrixXd work;
  for (double eps : kLadder) {
    const double jitter = eps * scale;
    if (jitter == 0.0) {
      out.llt.compute(A);
    } else {
      work = A;
      work.diagonal().array() += jitter;
      out.llt.compute(work);
    }
    if (out.llt.info() == Eigen::Success && out.llt.matrixLLT().diagonal().minCoeff() > 0.0) {
      out.jitter = jitter;
      out.ok = true;
      return out;
    }
  }
  return out;
}

}  // namespace tandem::gp
