#pragma once
/// @file
/// The model bundle: everything the filter, the daemon and the C API need for one or more
/// tasks, and its versioned, self-describing JSON file (docs/model.md, "Bundle schema").
///
/// A Bundle is immutable once trained or loaded (it shares its GP models by
/// shared_ptr<const>); a filter takes a TaskModel's `filter` and builds its own workspace.
///
/// File. One JSON object with the schema version, dimensions, the state layout (one object;
/// files with the former separate keys still load), DoF names (robot joint names as
/// in the URDF), units, the step period, per task the hyper-parameters, the training data and
/// every precomputed factor (Cholesky factors, K̃⁻¹ and β of each output), the initial belief,
/// the GPMP hyper-parameters and training report, the provenance and an optional
/// "recognizer" section (the recognise stage's, parsed there: recognise/model_file.hpp).
/// Scalars are JSON numbers (printed as the shortest decimal that reads back to the same
/// double); matrices are base64-encoded little-endian IEEE-754 doubles, so that save → load is
/// bit-exact and large models load fast. The JSON form's functions are in bundle_json.hpp: this
/// header (included by the real-time core) needs no JSON parser.
///
/// Loading checks everything: the JSON parses, format and schema version, every field's
/// presence and type (unknown fields are rejected), dimensions agree, all numbers are finite,
/// names are non-empty and unique, the initial covariance is symmetric PD, every stored
/// Cholesky factor is lower-triangular with a positive diagonal, and the GP rebuilt from the
/// stored data and hyper-parameters reproduces the stored factors, K̃⁻¹ and β. A bad file is
/// rejected with one tandem::Error that names the field and the reason, in the one format of
/// tandem's JSON files (core/json_reader.hpp): "<path>: model file: <field>: <reason>".

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tandem/core/json_reader.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/filter/tracker.hpp"
#include "tandem/learn/gpmp.hpp"
#include "tandem/model/state_layout.hpp"
#include "tandem/model/step_cost.hpp"

namespace tandem::model {

/// The version of the bundle schema this tandem writes and reads.
inline constexpr int kBundleSchemaVersion = 2;

/// How one GP's training set was built.
struct GpTrainingRecord {
  int pool = 0;                   ///< candidate points (all steps of all demonstrations)
  std::string selection;          ///< "farthest-point", "time-stride" or "all"
  double covering_radius = 0.0;   ///< of the chosen points over the pool (scaled inputs)
  std::vector<double> nlml;       ///< per output, at the optimum
};

/// One task: the GP-ADF model (f with delta targets, h) and its initial belief.
struct TaskModel {
  std::string label;
  std::shared_ptr<const filter::GpAdfModel> filter;
  Eigen::VectorXd initial_mean;  ///< m_0: mean of the demonstrations' initial states (D)
  Eigen::MatrixXd initial_cov;   ///< P_0: their covariance + ε I (D×D)
  int demonstrations = 0;
  double mean_duration = 0.0;    ///< [s]
  std::vector<learn::GpmpHyper> human_gpmp, robot_gpmp;  ///< per DoF, phase units
  GpTrainingRecord f_record, h_record;
  double estimated_step_us = 0.0;
  /// With TrainOptions::measure_cost: the step cost model N was chosen with, fitted on the
  /// training machine, and its timed sizes (model/cost_calibration.hpp). Informative; optional
  /// in the file ("step_cost"); absent = the bundle's TrainingSettings constants.
  bool cost_measured = false;
  StepCostModel step_cost;
  std::vector<CostSample> cost_samples;
  double style_variance_kept = 0.0;  ///< share of the human's variance the style keeps (0: no style)
  /// κ: factor h's noise variance was multiplied by in training (TrainOptions::calibration_folds);
  /// informative (h already holds it). 1: none. Optional in the file (default 1).
  double noise_inflation = 1.0;
  /// The phase rate's random walk (TrainOptions::rate_noise): the sd of ρ after one mean motion
  /// duration, relative to ρ̄; informative (f's rate noise already holds it, sd ρ̄·√ρ̄·rate_walk
  /// per step). 0: a constant rate (files written before it). Optional in the file (default 0).
  double rate_walk = 0.0;
  /// Mean normalised innovation squared of the calibration runs before and after κ (0: none).
  double calibration_nis_before = 0.0, calibration_nis_after = 0.0;
  /// The innovation gate's scale (filter::InnovationGate::nis_scale): the 99th percentile of the
  /// NIS on the calibration folds (demonstrations the filter had not seen) over χ²_F's, capped at
  /// 1. Below 1 the filter's predicted S is wider than its real innovations (a deterministic
  /// synthetic human), and the gate tests NIS / scale against χ²_F. Optional in the file
  /// (default 1).
  double nis_scale = 1.0;
  /// The noise of the novelty monitor's r = NIS / nis_scale (recognise::NoveltyMonitor) on the
  /// same folds, capped as the monitor caps it: its variance, and its lag-1 autocorrelation
  /// within a demonstration at the filter's step (`period`). The monitor's margin is the standard
  /// deviation of its moving average of such a series (AR(1)). 0, 0 (files written before it, or
  /// no folds): independent χ²_F samples, variance 2F. Optional in the file ("novelty_noise").
  double novelty_variance = 0.0, novelty_autocorrelation = 0.0;

  /// The innovation gate tandemd runs for this task at the filter's step `period` [s]: the false-
  /// alarm rate, re-acquisition time, jump factor and phase-slip shift given, and this task's
  /// nis_scale. @throws tandem::Error on bad values (filter::InnovationGate::for_period).
  filter::InnovationGate gate(double period, double false_alarm = filter::InnovationGate::kDefaultFalseAlarm,
                              double reacquire_s = filter::InnovationGate::kDefaultReacquireS,
                              double jump_factor = filter::InnovationGate::kDefaultJumpFactor,
                              double phase_slip = filter::InnovationGate::kDefaultPhaseSlip) const {
    return filter::InnovationGate::for_period(period, false_alarm, reacquire_s, nis_scale, jump_factor, phase_slip);
  }
};

struct InputFile {
  std::string path;
  std::uint64_t bytes = 0;
  std::string fnv1a64;  ///< 16 hex digits of the FNV-1a 64-bit hash of the content
};

struct Provenance {
  std::string tool;         ///< "tandem 0.1.0"
  std::string command;      ///< the command line that trained it
  std::string created_utc;  ///< ISO 8601
  std::vector<InputFile> inputs;
};

/// Training settings recorded in the file (informative; loading does not depend on them).
struct TrainingSettings {
  double budget_us = 0.0;
  int max_points = 0;
  int stride = 1;
  double ns_per_flop = 0.0, ns_per_exp = 0.0, overhead_us = 0.0;
  int gpmp_grid = 0, gpmp_restarts = 0, gp_restarts = 0;
  bool shared_length_scales = false;  ///< optional in the file (default false)
  bool sparse = false;                ///< TrainOptions::sparse; optional in the file (default false)
};

class Bundle {
 public:
  std::vector<std::string> human_dofs;  ///< observation names (F)
  std::vector<std::string> robot_dofs;  ///< joint names (URDF), n_joints
  std::string human_unit = "m", robot_unit = "rad";
  /// What the hidden state ξ holds and where (state_layout.hpp); `layout.joints` = joints().
  StateLayout layout;
  double period = 0.0;  ///< filter step period [s]
  std::vector<TaskModel> tasks;
  TrainingSettings training;
  Provenance provenance;

  int obs_dim() const { return static_cast<int>(human_dofs.size()); }
  int joints() const { return static_cast<int>(robot_dofs.size()); }
  /// The task with this label; throws tandem::Error listing the labels when absent.
  const TaskModel& task(const std::string& label) const;
  /// Throws tandem::Error with the first inconsistency (dimensions, names, finiteness). Not an
  /// options check (those are `std::string validate() const`, "" when valid): it guards the
  /// invariants of a model object at its two boundaries, before a save and after a load, where
  /// an inconsistent model is an error to raise, not a choice to report back.
  void check() const;
};

/// Writes the file (atomically: to "<path>.tmp", then renamed) with no recognizer (the
/// "recognizer" section null; recognise::save_model writes one). Throws on I/O failure.
void save_bundle(const Bundle& b, const std::string& path);
/// Reads and checks a file; throws tandem::Error("<path>: model file: <field>: <reason>"). The
/// "recognizer" section is only checked to be null or an object: recognise::load_model reads
/// the whole file, the recognizer parsed and checked against the bundle.
Bundle load_bundle(const std::string& path);

/// FNV-1a 64-bit hash of a file's content, 16 hex digits, and its size.
InputFile describe_input(const std::string& path);

/// Output names of f: "delta <state name>" for an increment output, "<state name>" for an
/// absolute one (as in the model file).
std::vector<std::string> f_output_names(const std::vector<std::string>& state_names,
                                        const std::vector<filter::Targets>& targets);

}  // namespace tandem::model
