// `tandem predict`: a recorded human observation CSV -> the filtered robot trajectory CSV.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "gate_flags.hpp"
#include "tandem/core/error.hpp"
#include "tandem/filter/tracker.hpp"
#include "tandem/io/lcm_log.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "tandem/recognise/model_file.hpp"
#include "tandem/recognise/novelty_monitor.hpp"

namespace tandem::cli {
namespace {

struct PredictArgs {
  std::string model, input, out, task, time_column, channel = io::kDefaultHumanChannel;
  int source_id = -1;
  std::vector<std::string> columns;
  double period = 0.0, obs_sd = 0.0;
  int digits = 9;
  transport::DaemonConfig daemon;  ///< only its gate_* settings: the flags of tandemd's gate (gate_flags.hpp)
};

std::string num(double v, int digits = 9) {
  if (!std::isfinite(v)) return "nan";
  char b[40];
  std::snprintf(b, sizeof b, "%.*g", digits, v);
  return b;
}

// --task auto: the task the model's recognizer decides on the whole stream (as tandemd would
// end up with, its replay filtering the stream from the start with that task).
// The novelty test applies (recognise::novelty_stream): a task whose filter does not explain
// the stream at its end is not chosen.
const model::TaskModel& recognised_task(const model::Bundle& b, const recognise::TaskRecognizer* rec,
                                        const io::Demonstration& human) {
  if (b.tasks.size() == 1) return b.tasks.front();
  require(rec != nullptr, "--task auto: the model has " + std::to_string(b.tasks.size()) +
                               " tasks and no recognizer; choose one with --task");
  const recognise::NoveltyTrace tr = recognise::novelty_stream(b, *rec, human);
  const Eigen::Index last = tr.decision.size() - 1;
  const int d = tr.decision(last);
  std::string eta;
  for (int c = 0; c < rec->tasks(); ++c)
    eta += (c ? ", " : "") + rec->task_names()[static_cast<std::size_t>(c)] + " " + num(tr.eta(last, c)) +
           " novelty " + num(tr.average(last, c));
  require(d >= 0, "--task auto: the task is unknown (eta: " + eta + "; novelty threshold " + num(tr.threshold) +
                      "): no task passes the decision rule and explains the motion best; choose one with --task");
  Eigen::Index first = 0;
  while (first + 1 < tr.decision.size() && tr.decision(first) != d) ++first;
  std::cout << "predict: task auto -> '" << rec->task_names()[static_cast<std::size_t>(d)]
            << "' (decided at sample " << first << " of " << human.samples() << "; eta: " << eta << ")\n";
  return b.tasks[static_cast<std::size_t>(d)];
}

int run_predict(const PredictArgs& a) {
  const recognise::ModelFile file = recognise::load_model(a.model);
  const model::Bundle& b = file.bundle;
  io::Demonstration d;
  std::vector<Eigen::Matrix3d> pose_cov;  // per sample of d: the pose's own covariance (log input)
  if (io::is_lcm_log(a.input)) {
    require(b.obs_dim() == 3, "an LCM log's human is a 3-D position; the model observes " +
                                  std::to_string(b.obs_dim()) + " DoFs");
    io::HumanLog h = io::read_human_log(a.input, a.channel, a.source_id, 3);
    std::cout << "predict: " << h.time.size() << " poses from '" << a.channel << "' (skipped: "
              << h.skipped_nonfinite << " non-finite, " << h.skipped_not_psd << " non-PSD covariance, "
              << h.skipped_not_after << " not after the previous)\n";
    d.source = h.source;
    d.dofs = b.human_dofs;
    d.time = h.time;
    d.position = h.position;
    d.velocity = io::estimate_velocity(d.time, d.position);
    pose_cov = std::move(h.cov);
  } else {
    io::CsvSchema schema;
    schema.position_columns = a.columns.empty() ? b.human_dofs : a.columns;
    require(static_cast<int>(schema.position_columns.size()) == b.obs_dim(),
            "--columns must name " + std::to_string(b.obs_dim()) + " human columns");
    schema.time_column = a.time_column;
    schema.sampling_period = a.period > 0 ? a.period : b.period;
    schema.min_samples = 3;
    d = io::load_demonstration_csv(a.input, schema);
  }
  const model::TaskModel& task = a.task.empty()      ? b.tasks.front()
                                 : a.task == "auto" ? recognised_task(b, file.recognizer.get(), d)
                                                    : b.task(a.task);
  const Eigen::MatrixXd obs = model::resample(d, b.period);
  const Eigen::MatrixXd Sp = a.obs_sd * a.obs_sd * Eigen::MatrixXd::Identity(b.obs_dim(), b.obs_dim());
  // Σ_π per step: --obs-sd², plus (log input) the covariance of the newest pose at or before it.
  std::vector<Eigen::MatrixXd> Sps(static_cast<size_t>(obs.rows()), Sp);
  for (size_t k = 0, i = 0; k < Sps.size() && !pose_cov.empty(); ++k) {
    const double t = static_cast<double>(k) * b.period;
    while (i + 1 < pose_cov.size() && d.time(static_cast<Eigen::Index>(i + 1)) <= t + 1e-12) ++i;
    Sps[k] += pose_cov[i];
  }
  // The daemon's gate (tandemd's gate_* settings, the same defaults).
  const transport::DaemonConfig& g = a.daemon;
  const filter::InnovationGate gate =
      task.gate(b.period, g.gate_false_alarm, g.gate_reacquire_s, g.gate_jump_factor, g.gate_phase_slip);
  const model::FilteredSequence r = model::filter_sequence(task, obs, Sps, gate);

  std::ofstream out(a.out);
  require(static_cast<bool>(out), "cannot write '" + a.out + "'");
  const auto names = b.layout.names(b.robot_dofs);
  out << "step,time_s";
  for (const auto& n : names) out << "," << n << "_mean," << n << "_sd";
  for (const auto& n : b.human_dofs) out << ",innovation_" << n;
  out << ",log_lik,status,out_of_support,jitter,nis";
  const Eigen::Index modes = r.mode_p.cols() > 1 ? r.mode_p.cols() : 0;  // rate modes: their probabilities
  for (Eigen::Index j = 0; j < modes; ++j) out << ",mode_" << j << "_p";
  out << "\n";
  int failed = 0, oos = 0;
  for (Eigen::Index k = 0; k < obs.rows(); ++k) {
    out << k << "," << num(k * b.period);
    const int g = a.digits;
    for (Eigen::Index c = 0; c < r.mean.cols(); ++c) out << "," << num(r.mean(k, c), g) << "," << num(r.sd(k, c), g);
    for (Eigen::Index c = 0; c < r.innovation.cols(); ++c) out << "," << num(r.innovation(k, c), g);
    const auto ks = static_cast<size_t>(k);
    out << "," << num(r.log_lik(k), g) << "," << r.status[ks] << "," << r.out_of_support[ks] << ","
        << num(r.jitter[ks], g) << "," << num(r.nis(k), g);
    for (Eigen::Index j = 0; j < modes; ++j) out << "," << num(r.mode_p(k, j), g);
    out << "\n";
    failed += r.status[ks] != 0 && r.status[ks] != static_cast<int>(filter::StepCode::gated);
    oos += r.out_of_support[ks];
  }
  require(static_cast<bool>(out), "error while writing '" + a.out + "'");
  std::cout << "predict: task '" << task.label << "', " << obs.rows() << " steps of " << b.period
            << " s, median step " << r.step_us_median << " us, " << failed << " failed, " << oos
            << " out of support, " << r.gated << " gated (" << r.jumps << " as jumps), " << r.slips << " taken as phase slips, "
            << r.reacquisitions << " re-acquisitions -> " << a.out
            << "\n";
  return 0;
}

}  // namespace

Runner add_predict_command(CLI::App& app) {
  auto a = std::make_shared<PredictArgs>();
  CLI::App* c = app.add_subcommand(
      "predict", "Run a model's GP-ADF filter over a recorded human observation CSV and write the "
                 "robot trajectory (mean and sd per state, innovation, log-likelihood, flags)");
  c->add_option("model", a->model, "model file (tandem train)")->required()->check(CLI::ExistingFile);
  c->add_option("human", a->input,
                "human observation CSV, or an LCM log (lcm-logger) of human_pose_t messages: then each "
                "pose's position covariance is added to Sigma_pi")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("--channel", a->channel, "LCM log input: the pose channel")->capture_default_str();
  c->add_option("--source-id", a->source_id, "LCM log input: only poses of this source (-1: any)")
      ->capture_default_str();
  c->add_option("-o,--out", a->out, "output CSV")->required();
  c->add_option("--task", a->task,
                "task label, or \"auto\": the one the model's recognizer decides (default: the first task)");
  c->add_option("--columns", a->columns, "human columns (default: the model's human DoF names)")->delimiter(',');
  c->add_option("--time-column", a->time_column, "time column [s] (default: rows --period apart)");
  c->add_option("--period", a->period, "row period of the CSV [s] (default: the model's step)")
      ->check(CLI::PositiveNumber);
  c->add_option("--digits", a->digits,
                 "significant digits of the output's numbers (17: every double exactly, to compare bit for bit)")
      ->capture_default_str()
      ->check(CLI::Range(3, 17));
  c->add_option("--obs-sd", a->obs_sd, "extra observation noise sd per human DoF (Sigma_pi)")
      ->check(CLI::NonNegativeNumber);
  add_gate_flags(c, a->daemon, {"gate_false_alarm", "gate_reacquire_s", "gate_jump_factor", "gate_phase_slip"});
  return [a] { return run_predict(*a); };
}

}  // namespace tandem::cli
