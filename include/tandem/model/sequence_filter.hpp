#pragma once
/// @file
/// Runs a task's GP-ADF filter (tandem/filter/gp_adf.hpp, the code the daemon uses) over a
/// recorded human observation sequence: the offline counterpart of the live loop, used by
/// `tandem predict` and the evaluations.
///
/// Row 0 is the initial belief N(m_0, P_0) of the task (math-spec §6 "Initialisation"); its
/// innovation and log-likelihood are those of π_0 under the moments of h at that belief (no
/// update). Every later row k is one update of filter::Tracker (the daemon's own belief holder,
/// tandem/filter/tracker.hpp) with π_k: predict through f, update with π_k (filter::step bit for
/// bit). Only the next state is estimated each step; past rows are never revised. A failed step
/// keeps the previous belief and records its code, so no NaN is ever written as a target.

#include <Eigen/Core>
#include <vector>

#include "tandem/filter/tracker.hpp"
#include "tandem/io/demonstration.hpp"
#include "tandem/model/bundle.hpp"

namespace tandem::model {

struct FilteredSequence {
  Eigen::MatrixXd mean;        ///< T×D belief means
  Eigen::MatrixXd sd;          ///< T×D square roots of the belief variances
  Eigen::MatrixXd innovation;  ///< T×F, π_k − m_h (NaN when the step failed before (U1))
  Eigen::VectorXd log_lik;     ///< T, log N(π_k | m_h, S) (NaN when not computed)
  std::vector<int> status;     ///< T, 0 = ok, else the filter::StepCode value
  std::vector<int> out_of_support;  ///< T, 1 when f or h was out of support (§11.4)
  std::vector<double> jitter;  ///< T, jitter added to S
  Eigen::VectorXd nis;         ///< T, normalised innovation squared (what the gate tests; NaN when not computed)
  /// T×M, the rate modes' probabilities after each row (filter::Tracker::mode_probabilities();
  /// M = 1, all ones, without rate modes).
  Eigen::MatrixXd mode_p;
  long gated = 0;              ///< rows the innovation gate turned away (status StepCode::gated: the row is the prediction)
  long jumps = 0;              ///< of `gated`, those the gate's jump test turned away (filter::Tracker::jumps())
  long reacquisitions = 0;     ///< times the gate opened again (filter::Tracker::reacquisitions())
  long slips = 0;              ///< rows above the gate taken as phase slips (filter::Tracker::slips(); status ok)
  double step_us_median = 0.0; ///< measured wall time per step (median over rows 1..T−1)
};

/// Filters T ≥ 1 observations (rows of `obs`, T×F) with the constant extra observation
/// covariance `Sigma_pi` (F×F, PSD; zero allowed), through the tracker's innovation `gate`
/// (filter::InnovationGate::for_period(bundle.period) is what tandemd and `tandem predict` run;
/// the default is the tracker's, re-acquiring after 6 steps). Throws
/// tandem::Error on wrong dimensions, NaN input or a bad gate (checked up front; the loop itself
/// never throws).
FilteredSequence filter_sequence(const TaskModel& task, const Eigen::MatrixXd& obs,
                                 const Eigen::MatrixXd& Sigma_pi,
                                 const filter::InnovationGate& gate = filter::InnovationGate{});
/// The same with an observation covariance per row (T matrices F×F: each pose's own Σ_π).
FilteredSequence filter_sequence(const TaskModel& task, const Eigen::MatrixXd& obs,
                                 const std::vector<Eigen::MatrixXd>& Sigma_pis,
                                 const filter::InnovationGate& gate = filter::InnovationGate{});

/// A demonstration resampled by linear interpolation onto t_k = k·period, k = 0 … ⌊duration /
/// period⌋ (positions only): the observation rows a filter at that period sees.
Eigen::MatrixXd resample(const io::Demonstration& d, double period);

}  // namespace tandem::model
