#pragma once
/// @file
/// Choice of the training points of a GP from a larger pool (all time steps of all
/// demonstrations), so that a small N still covers every demonstration.
///
/// Method: greedy farthest-point traversal (Gonzalez' k-center heuristic) in the input space
/// scaled per dimension by the pool's standard deviation. The first point is the pool point
/// nearest to the pool mean; each next point is the pool point farthest from all points chosen
/// so far (ties: the lowest index). The covering radius of the result is at most twice the
/// optimal k-center radius. Repeated inputs (a robot standing still over many steps) are
/// taken once, which also keeps the Gram matrix well conditioned. Deterministic.

#include <Eigen/Core>
#include <vector>

namespace tandem::model {

/// Indices (into the rows of `pool`, P×D) of n ≤ P points, in the order chosen.
/// O(n·P·D). Throws tandem::Error if n > P, n < 1 or the pool has NaN/Inf.
std::vector<int> farthest_point_selection(const Eigen::MatrixXd& pool, int n);

/// Covering radius: the largest distance (in the same scaled metric) from a pool point to its
/// nearest chosen point. O(|chosen|·P·D). For tests and `tandem train`'s report.
double covering_radius(const Eigen::MatrixXd& pool, const std::vector<int>& chosen);

}  // namespace tandem::model
