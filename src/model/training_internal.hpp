#pragma once
// Private to libtandem: the helpers that training.cpp (fit_task, train_bundle),
// demonstration_encoding.cpp (encode_demonstrations), training_sets.cpp, noise_calibration.cpp
// and cost_calibration.cpp share.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "tandem/filter/gp_adf.hpp"
#include "tandem/gp/gp_model.hpp"
#include "tandem/model/state_layout.hpp"
#include "tandem/model/training.hpp"

namespace tandem::model::detail {

inline void report(const Progress& p, double f, const std::string& s) {
  if (p) p(std::clamp(f, 0.0, 1.0), s);
}

// The rows idx of A, in that order (training.cpp).
/// Targets that do not vary (a joint that never moves, the increments of a rate or a style;
/// relative spread ≤ 1e-12): training gives the output fixed tiny scales and exactly constant
/// targets (train_outputs), so that it is static in the filter (no moment matching,
/// filter::GpAdfModel::static_outputs) and the step budget leaves it out.
inline bool constant_targets(const Eigen::Ref<const Eigen::VectorXd>& y) {
  const double ymean = y.mean();
  return (y.array() - ymean).abs().maxCoeff() <= 1e-12 * (1.0 + std::abs(ymean));
}

Eigen::MatrixXd rows_of(const Eigen::MatrixXd& A, const std::vector<int>& idx);

// The tracker's jump test's step limit (GpAdfModel::observation_step_limit): per observation
// channel the largest change between two consecutive grid steps of the recorded human positions
// (what a filter is fed), or of the smoothed ones when those are not known; a channel that never
// changes gets a floor far below any real motion, so the limit stays > 0; empty without
// sequences (demonstration_encoding.cpp).
Eigen::VectorXd observation_step_limit(const GridSequences& seq);

// m_0, P_0 from the demonstrations' first states, the rows of `first` (training.cpp).
void initial_belief(const Eigen::MatrixXd& first, const TrainOptions& options, const StateLayout& layout,
                    Eigen::VectorXd& m0, Eigen::MatrixXd& P0);

// Each output of Y with which[a] set: its noise raised to what it makes on the demonstrations
// (group) it has not seen (noise_calibration.cpp).
void calibrate_noise(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y, const std::vector<int>& group,
                     const std::vector<char>& which, gp::GpHyper& h, const Eigen::VectorXd& mean);

struct Calibration {
  double kappa = 1.0, nis_before = 0.0, nis_after = 0.0;
  /// The 99th percentile of the folds' NIS values at the final κ (0: no folds): the innovation
  /// gate's scale (TaskModel::nis_scale) comes from it.
  double nis_q99 = 0.0;
  /// TaskModel::nis_scale from nis_q99 (1: no folds).
  double nis_scale = 1.0;
  /// TaskModel::novelty_variance and novelty_autocorrelation: r = NIS / nis_scale on the folds
  /// (0, 0: no folds).
  double r_variance = 0.0, r_autocorrelation = 0.0;
};

// The inflation κ of h's noise variance, by folds over the demonstrations
// (TrainOptions::calibration_folds; noise_calibration.cpp).
/// The pool a sparse model (TrainOptions::sparse) is conditioned on, each row's demonstration
/// beside it: f's rows (targets with f's static outputs already at their prior mean) and h's.
struct SparsePool {
  const Eigen::MatrixXd &Xf, &Yf, &Xh, &Yh;
  const std::vector<int> &group_f, &group_h;
};

/// With `pool` (the model's f and h sparse), each fold's f and h are FITC models of the other
/// folds' inducing points conditioned on the other folds' pool rows, so that κ and the NIS tail
/// are those of the sparse model; without, exact models of the other folds' points.
Calibration calibrate_inflation(const filter::GpAdfModel& full, const std::vector<filter::Targets>& targets,
                                const std::vector<int>& gf, const std::vector<int>& gh, const GridSequences& seq,
                                const Eigen::MatrixXd& first, const TrainOptions& options, const StateLayout& layout,
                                const SparsePool* pool = nullptr);

// How one output of f or h is trained (training.cpp's train_outputs): its prior mean and the
// inputs it ignores, and a floor on its length-scales.
struct OutputSpec {
  bool constant_mean = true;
  std::vector<int> ignored_inputs;
  std::vector<double> ell_floor;
};

struct OutputSpecs {
  std::vector<OutputSpec> f, h;
};

// The outputs' specs for the state layout: with a style state the joints' outputs and h ignore
// the joints (and the rate) as inputs and keep a floor on the style's length-scales; the phase
// advance Δs = ρ is a function of the rate alone (training_sets.cpp).
OutputSpecs output_specs(const StateLayout& L, const TrainOptions& options, const std::vector<filter::Targets>& targets,
                         Eigen::Index F);

// The training pools: f's inputs ξ_{k−1} (with advanced inputs B ξ: s + ρ) and targets (ξ_k, or
// its increment for a delta target, Δs − ρ for the advance), h's inputs ξ_k and targets π_k,
// each row's demonstration and each demonstration's first state; a state dimension that never
// moves made exactly constant (training_sets.cpp).
struct Pools {
  Eigen::MatrixXd Xf, Yf, Xh, Yh, first;
  std::vector<int> group_f, group_h;  // demonstration of each pool row
};

Pools build_pools(const GridSequences& seq, const std::vector<filter::Targets>& targets, bool advance, bool adv_in,
                  const StateLayout& L, Eigen::Index nf, Eigen::Index nh);

// The pool rows a GP keeps: every row when n covers the pool, else n by the selection rule; the
// record gets the pool size, the rule and the covering radius (training_sets.cpp).
std::vector<int> select_points(const Eigen::MatrixXd& X, int n, Selection selection, GpTrainingRecord& rec);

}  // namespace tandem::model::detail
