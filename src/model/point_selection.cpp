#include "tandem/model/point_selection.hpp"

#include <cmath>
#include <limits>
#include <string>

#include "tandem/core/error.hpp"

namespace tandem::model {
namespace {

Eigen::MatrixXd scaled(const Eigen::MatrixXd& pool) {
  const Eigen::RowVectorXd mean = pool.colwise().mean();
  Eigen::MatrixXd Z = pool.rowwise() - mean;
  for (Eigen::Index d = 0; d < Z.cols(); ++d) {
    const double s = std::sqrt(Z.col(d).squaredNorm() / std::max<double>(1.0, double(Z.rows() - 1)));
    if (s > 1e-12) Z.col(d) /= s;  // a constant dimension contributes nothing
  }
  return Z;
}

}  // namespace

std::vector<int> farthest_point_selection(const Eigen::MatrixXd& pool, int n) {
  const Eigen::Index P = pool.rows();
  require(n >= 1 && n <= P, "point selection: asked for " + std::to_string(n) + " of " +
                                std::to_string(P) + " points");
  require(pool.allFinite(), "point selection: the pool contains NaN or Inf");
  const Eigen::MatrixXd Z = scaled(pool);
  std::vector<int> chosen;
  chosen.reserve(static_cast<size_t>(n));
  Eigen::Index first = 0;
  Z.rowwise().squaredNorm().minCoeff(&first);  // nearest to the (scaled) mean, lowest index
  Eigen::VectorXd dist = Eigen::VectorXd::Constant(P, std::numeric_limits<double>::infinity());
  Eigen::Index next = first;
  for (int k = 0; k < n; ++k) {
    chosen.push_back(static_cast<int>(next));
    const Eigen::RowVectorXd z = Z.row(next);
    for (Eigen::Index i = 0; i < P; ++i) dist(i) = std::min(dist(i), (Z.row(i) - z).squaredNorm());
    dist.maxCoeff(&next);
  }
  return chosen;
}

double covering_radius(const Eigen::MatrixXd& pool, const std::vector<int>& chosen) {
  require(!chosen.empty(), "covering radius: nothing chosen");
  const Eigen::MatrixXd Z = scaled(pool);
  double worst = 0.0;
  for (Eigen::Index i = 0; i < Z.rows(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (int c : chosen) best = std::min(best, (Z.row(i) - Z.row(c)).squaredNorm());
    worst = std::max(worst, best);
  }
  return std::sqrt(worst);
}

}  // namespace tandem::model
