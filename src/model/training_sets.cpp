// The training sets of f and h (training_internal.hpp): how each output is trained
// (output_specs), the pools of every demonstration's grid sequence (build_pools) and the points
// a GP keeps from a pool (select_points).
#include <cmath>
#include <vector>

#include "tandem/model/point_selection.hpp"
#include "training_internal.hpp"

namespace tandem::model::detail {

OutputSpecs output_specs(const StateLayout& L, const TrainOptions& options, const std::vector<filter::Targets>& targets,
                         Eigen::Index F) {
  const Eigen::Index D = L.dim(), Dq = L.joint_dims(), i_phase = L.phase_index(), i_rate = L.rate_index();
  const auto [style_begin, style_count] = L.style_range();
  const bool styled = style_count > 0;
  OutputSpecs spec;
  spec.f.resize(static_cast<size_t>(D));
  spec.h.resize(static_cast<size_t>(F));
  for (Eigen::Index a = 0; a < D; ++a) {
    OutputSpec& o = spec.f[static_cast<size_t>(a)];
    o.constant_mean = targets[static_cast<size_t>(a)] == filter::Targets::absolute;
    if (a < Dq && styled) {
      for (Eigen::Index d = 0; d < Dq; ++d) o.ignored_inputs.push_back(static_cast<int>(d));
      if (options.rate_invariant_joints && i_rate >= 0) o.ignored_inputs.push_back(static_cast<int>(i_rate));
    }
    if (a == i_phase && i_rate >= 0)  // Δs = ρ: a function of the rate alone
      for (Eigen::Index d = 0; d < D; ++d)
        if (d != i_rate) o.ignored_inputs.push_back(static_cast<int>(d));
  }
  std::vector<double> style_floor(static_cast<size_t>(D), 0.0);
  for (int d = style_begin; d < style_begin + style_count; ++d)
    style_floor[static_cast<size_t>(d)] = options.style_ell_floor;
  if (styled)
    for (Eigen::Index a = 0; a < Dq; ++a) spec.f[static_cast<size_t>(a)].ell_floor = style_floor;
  for (OutputSpec& o : spec.h) {
    if (styled) o.ell_floor = style_floor;
    o.constant_mean = options.gp.constant_mean;
    if (styled) {
      for (Eigen::Index d = 0; d < Dq; ++d) o.ignored_inputs.push_back(static_cast<int>(d));
      if (i_rate >= 0) o.ignored_inputs.push_back(static_cast<int>(i_rate));
    }
  }
  return spec;
}

Pools build_pools(const GridSequences& seq, const std::vector<filter::Targets>& targets, bool advance, bool adv_in,
                  const StateLayout& L, Eigen::Index nf, Eigen::Index nh) {
  const Eigen::Index D = L.dim(), F = seq.obs[0].cols(), i_phase = L.phase_index(), i_rate = L.rate_index();
  Pools p;
  p.Xf.resize(nf, D);
  p.Yf.resize(nf, D);
  p.Xh.resize(nh, D);
  p.Yh.resize(nh, F);
  p.first.resize(static_cast<Eigen::Index>(seq.state.size()), D);
  Eigen::Index i = 0, j = 0;
  for (size_t r = 0; r < seq.state.size(); ++r) {
    const Eigen::MatrixXd& x = seq.state[r];
    const Eigen::Index K = x.rows();
    p.group_f.insert(p.group_f.end(), static_cast<size_t>(K - 1), static_cast<int>(r));
    p.group_h.insert(p.group_h.end(), static_cast<size_t>(K), static_cast<int>(r));
    p.first.row(static_cast<Eigen::Index>(r)) = x.row(0);
    p.Xf.middleRows(i, K - 1) = x.topRows(K - 1);
    p.Yf.middleRows(i, K - 1) = x.bottomRows(K - 1);
    for (Eigen::Index d = 0; d < D; ++d)
      if (targets[static_cast<size_t>(d)] != filter::Targets::absolute)
        p.Yf.block(i, d, K - 1, 1) -= x.block(0, d, K - 1, 1);
    if (advance) p.Yf.block(i, i_phase, K - 1, 1) -= x.block(0, i_rate, K - 1, 1);  // Δs − ρ
    if (adv_in) p.Xf.block(i, i_phase, K - 1, 1) += x.block(0, i_rate, K - 1, 1);   // inputs B ξ: s + ρ
    i += K - 1;
    p.Xh.middleRows(j, K) = x;
    p.Yh.middleRows(j, K) = seq.obs[r];
    j += K;
  }
  // A state dimension that does not move in any demonstration (e.g. a joint held fixed) is made
  // exactly constant: otherwise retrieval round-off gives it a spread of ~1e-12, its
  // length-scale follows that spread and the smallest deviation at run time puts the state
  // out of support.
  for (Eigen::Index d = 0; d < D; ++d) {
    const double mu = p.Xh.col(d).mean();
    const double sd = std::sqrt((p.Xh.col(d).array() - mu).square().mean());
    if (sd <= 1e-9 * (1.0 + std::abs(mu))) {
      p.Xh.col(d).setConstant(mu);
      p.Xf.col(d).setConstant(mu);
      if (targets[static_cast<size_t>(d)] == filter::Targets::absolute) p.Yf.col(d).setConstant(mu); else p.Yf.col(d).setZero();
      for (Eigen::Index r = 0; r < p.first.rows(); ++r) p.first(r, d) = mu;
    }
  }
  return p;
}

std::vector<int> select_points(const Eigen::MatrixXd& X, int n, Selection selection, GpTrainingRecord& rec) {
  rec.pool = static_cast<int>(X.rows());
  std::vector<int> idx;
  if (n >= X.rows()) {
    rec.selection = "all";
    for (int k = 0; k < X.rows(); ++k) idx.push_back(k);
  } else if (selection == Selection::time_stride) {
    rec.selection = "time-stride";
    for (int k = 0; k < n; ++k)
      idx.push_back(static_cast<int>(std::llround(double(k) * double(X.rows() - 1) / double(std::max(1, n - 1)))));
  } else {
    rec.selection = "farthest-point";
    idx = farthest_point_selection(X, n);
  }
  rec.covering_radius = covering_radius(X, idx);
  return idx;
}

}  // namespace tandem::model::detail
