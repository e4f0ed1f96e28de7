// `tandem inspect`: what a model file holds, and what it costs.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "tandem/core/error.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/model/cost_calibration.hpp"
#include "tandem/recognise/model_file.hpp"

namespace tandem::cli {
namespace {

struct InspectArgs {
  std::string model;
  int repeats = 20;
};

// One whole step from the task's initial belief, observation = the mean human training target
// (a representative step), timed as the training's calibration times it.
double measure_step_us(const model::TaskModel& t, int repeats) {
  const Eigen::VectorXd pi = t.filter->h().targets().colwise().mean().transpose();
  return model::measure_step_us(*t.filter, t.initial_mean, t.initial_cov, pi, repeats, 2);
}

void print_gp(const char* name, const gp::GpModel& g, const std::vector<std::string>& out_names) {
  std::cout << "    " << name << ": N = " << g.n() << ", D = " << g.d() << ", E = " << g.e() << "\n";
  for (int a = 0; a < g.e(); ++a) {
    std::cout << "      " << std::left << std::setw(28) << out_names[static_cast<size_t>(a)] << std::right
              << " alpha " << std::setw(10) << std::exp(g.hyper().log_sf(a)) << "  sigma_n "
              << std::setw(10) << std::exp(g.hyper().log_sn(a)) << "  ell";
    for (int d = 0; d < g.d(); ++d) std::cout << " " << std::exp(g.hyper().log_ell(a, d));
    std::cout << "\n";
  }
}

void print_recognizer(const model::Bundle& b, const recognise::TaskRecognizer* r) {
  if (!r) {
    std::cout << "  recognizer: none ("
              << (b.tasks.size() < 2 ? "one task: nothing to recognise, tandemd --task auto runs it"
                                     : "trained without one: tandemd needs --task LABEL")
              << ")\n";
    return;
  }
  const recognise::FeatureWindow& w = r->window();
  std::cout << "  recognizer: " << r->tasks() << " tasks one-vs-rest (Laplace GP classifiers), "
            << r->classifier(0).n() << " training windows (whole streams and their beginnings); window " << w.nominal_seconds
            << " s nominal = path " << w.path_length << " " << b.human_unit << ", " << w.points
            << " points" << (w.relative_to_start ? ", relative to the start" : "");
  if (w.min_step > 0.0) std::cout << ", dead band " << w.min_step << " " << b.human_unit;
  std::cout << "; decide at eta >= " << r->rule().threshold << ", keep while >= "
            << r->rule().release << ", not before " << 100.0 * r->rule().min_progress
            << " % of the window\n";
  for (int c = 0; c < r->tasks(); ++c)
    std::cout << "    " << r->task_names()[static_cast<size_t>(c)] << ": alpha "
              << std::exp(r->classifier(c).hyper().log_sf) << ", log evidence "
              << r->classifier(c).mode().log_evidence << "\n";
  if (!r->partial_classifiers().empty())
    std::cout << "    while the window fills: classifiers of their own, " << r->partial_classifiers().front().n()
              << " training windows (the streams' beginnings at the window's feature points)\n";
  if (r->has_later())
    std::cout << "    later window: from " << r->later().offset << " " << b.human_unit << " of the first window's path, path "
              << r->later().window.path_length << " " << b.human_unit << ", classifiers of their own on "
              << r->later().classifiers.front().n()
              << " training windows; it decides where the first window has not, and overrides it once complete\n";
  std::cout << "    settings: " << (r->selection().empty() ? "given on the command line" : r->selection()) << "\n";
}

int run_inspect(const InspectArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  const recognise::ModelFile file = recognise::load_model(a.model);
  const model::Bundle& b = file.bundle;
  const double load_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::cout << std::setprecision(4);
  std::cout << a.model << ": " << std::filesystem::file_size(a.model) << " bytes, schema version "
            << model::kBundleSchemaVersion << ", loaded and checked in " << load_ms << " ms\n";
  std::cout << "  made by " << b.provenance.tool << " on " << b.provenance.created_utc << ": "
            << b.provenance.command << " (" << b.provenance.inputs.size() << " input files)\n";
  const auto sn = b.layout.names(b.robot_dofs);
  std::cout << "  state " << b.layout.describe() << ", D = " << b.layout.dim() << ":";
  for (const auto& n : sn) std::cout << " " << n;
  std::cout << " [" << b.robot_unit << ", " << b.robot_unit << "/s]\n  observation F = " << b.obs_dim() << ":";
  for (const auto& n : b.human_dofs) std::cout << " " << n;
  std::cout << " [" << b.human_unit << "]\n  step period " << b.period << " s; training budget "
            << b.training.budget_us << " us per step"
            << (b.training.shared_length_scales ? ", shared length-scales" : "")
            << (b.training.sparse ? ", sparse (FITC)" : "") << "\n";
  print_recognizer(b, file.recognizer.get());
  std::cout << "  tasks: " << b.tasks.size() << "\n";
  for (const auto& t : b.tasks) {
    std::cout << "  task '" << t.label << "': " << t.demonstrations << " demonstrations, mean duration "
              << t.mean_duration << " s\n    N_f = " << t.filter->f().n() << " (" << t.f_record.selection
              << " of " << t.f_record.pool << "), N_h = " << t.filter->h().n() << " ("
              << t.h_record.selection << " of " << t.h_record.pool << ")\n";
    if (t.filter->f().sparse() || t.filter->h().sparse())
      std::cout << "    sparse (FITC): the N_f and N_h points are inducing inputs conditioned on "
                << t.filter->f().n_data() << " and " << t.filter->h().n_data() << " data\n";
    std::cout << "    step cost: estimated "
              << t.estimated_step_us << " us, measured here " << measure_step_us(t, a.repeats) << " us (the smaller of two medians of "
              << a.repeats << ")\n";
    if (t.cost_measured) {
      std::cout << "    step cost model measured at training: " << t.step_cost.ns_per_flop << " ns/flop, "
                << t.step_cost.ns_per_exp << " ns/exp, overhead " << t.step_cost.overhead_us << " us; timed (N_f, N_h: us):";
      for (const model::CostSample& x : t.cost_samples)
        std::cout << " (" << x.n_f << ", " << x.n_h << ": " << x.measured_us << ")";
      std::cout << "\n";
    } else {
      std::cout << "    step cost model: fixed constants " << b.training.ns_per_flop << " ns/flop, "
                << b.training.ns_per_exp << " ns/exp, overhead " << b.training.overhead_us << " us\n";
    }
    if (b.layout.style > 0)
      std::cout << "    style: " << b.layout.style << " coordinate(s), keeping " << t.style_variance_kept
                << " of the human's variance\n";
    if (b.layout.rate_index() >= 0) {
      const int ir = b.layout.rate_index();
      std::cout << "    phase rate: mean " << t.initial_mean(ir) << " per step, "
                << (t.rate_walk > 0 ? "a random walk of sd " + std::to_string(t.rate_walk) +
                                          " x the mean rate per mean motion (f's rate noise " +
                                          std::to_string(std::exp(t.filter->f().hyper().log_sn(ir))) + " per step)"
                                    : std::string("constant within a motion (no random walk)"))
                << "\n";
      if (const filter::RateModes& rm = t.filter->rate_modes(); rm.on()) {
        std::cout << "    rate modes (IMM): " << rm.count << " modes;";
        for (size_t j = 0; j < static_cast<size_t>(rm.count); ++j)
          std::cout << " mode " << j << " walk " << rm.walk[j] << " (+" << rm.extra_var[j] << " variance per step), "
                    << "stays with probability " << rm.transition[j][j] << ", initially " << rm.initial[j]
                    << (j + 1 < static_cast<size_t>(rm.count) ? ";" : "\n");
      }
    }
    std::cout << "    innovation gate: NIS scale " << t.nis_scale
              << (t.nis_scale < 1.0 ? " (the filter's S is wider than its innovations on unseen demonstrations; "
                                      "the gate tests NIS / scale)"
                                    : " (none)")
              << "\n";
    if (t.novelty_variance > 0.0)
      std::cout << "    novelty noise: r = NIS / scale on unseen demonstrations has variance " << t.novelty_variance
                << " and lag-1 autocorrelation " << t.novelty_autocorrelation
                << " (the novelty test's margin is its moving average's sd)\n";
    else
      std::cout << "    novelty noise: not measured (the novelty test's margin assumes independent chi^2 samples)\n";
    if (const Eigen::VectorXd& L = t.filter->observation_step_limit(); L.size()) {
      std::cout << "    jump test: largest step of the demonstrations per observation channel";
      for (Eigen::Index i = 0; i < L.size(); ++i)
        std::cout << (i ? ", " : " ") << b.human_dofs[static_cast<size_t>(i)] << " " << L(i);
      std::cout << " (a pose farther from the previous one than the gate's jump factor times this is a glitch)\n";
    }
    print_gp("f (\"delta\": increment, \"advance\": increment beyond the rate, else next value)", t.filter->f(), model::f_output_names(sn, t.filter->targets()));
    print_gp("h", t.filter->h(), b.human_dofs);
  }
  return 0;
}

}  // namespace

Runner add_inspect_command(CLI::App& app) {
  auto a = std::make_shared<InspectArgs>();
  CLI::App* c = app.add_subcommand(
      "inspect", "Show a model file's dimensions, tasks, hyper-parameters, training-set sizes, "
                 "estimated and measured step cost, file size and load time");
  c->add_option("model", a->model, "model file")->required()->check(CLI::ExistingFile);
  c->add_option("--repeats", a->repeats, "filter steps per median (two medians per task, the smaller printed)")->check(CLI::Range(1, 10000));
  return [a] { return run_inspect(*a); };
}

}  // namespace tandem::cli
