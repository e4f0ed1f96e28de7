// `tandem train`: paired demonstrations (a manifest) -> a model bundle file.
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "progress_bar.hpp"
#include "recognizer_flags.hpp"
#include "tandem/core/error.hpp"
#include "tandem/model/training.hpp"
#include "tandem/recognise/bundle_recognizer.hpp"
#include "tandem/recognise/model_file.hpp"

namespace tandem::cli {
namespace {

struct TrainArgs {
  std::string manifest, out, state = "positions", style = "auto";
  bool phase = true, phase_rate = false, no_progress = false;
  model::TrainOptions options;
  std::string command;
  RecognizerFlags recognizer;  // the task recognizer, trained when the manifest has >= 2 tasks
  bool no_recognizer = false;
  std::string step_cost = "measure";
};

int run_train(TrainArgs& a) {
  a.options.velocities = a.state == "positions+velocities";
  a.options.phase = a.phase;
  if (a.style == "auto") {
    a.options.style = a.phase ? model::kStyleAuto : 0;  // no phase: no style
  } else {
    char* end = nullptr;
    const long v = std::strtol(a.style.c_str(), &end, 10);
    require(!a.style.empty() && end && *end == '\0' && v >= 0 && v <= 16,
            "--style: expected 'auto' or an integer in [0, 16], got '" + a.style + "'");
    a.options.style = static_cast<int>(v);
  }
  // A style state needs the phase rate; without a style the phase rate is its own choice.
  a.options.phase_rate = a.phase && (a.options.style != 0 || a.phase_rate);
  const std::string bad = a.options.validate();
  require(bad.empty(), bad);
  const recognise::RecognizerOptions rec_options = a.recognizer.resolved();
  for (const std::string& why : {rec_options.features.validate(), rec_options.decision.validate()})
    require(why.empty(), "recognizer options: " + why);  // before the long f/h training
  const io::Manifest m = io::load_manifest(a.manifest);
  const auto t0 = std::chrono::steady_clock::now();
  recognise::ModelFile file;
  {
    ProgressBar bar(!a.no_progress);
    file.bundle = model::train_bundle(m, a.options, a.command,
                                      [&](double f, const std::string& s) { bar.update(f, s); });
  }
  const model::Bundle& b = file.bundle;
  recognise::RecognizerTrainReport rec;
  if (!a.no_recognizer) file.recognizer = recognise::train_recognizer(m, b, rec_options, &rec);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  recognise::save_model(file, a.out);
  std::cout << "train: " << b.tasks.size() << " task(s), state " << b.layout.describe()
            << " (D = " << b.layout.dim() << ", F = " << b.obs_dim()
            << "), step " << b.period << " s, trained in " << secs << " s -> " << a.out << " ("
            << std::filesystem::file_size(a.out) << " bytes)\n";
  for (const auto& t : b.tasks)
    std::cout << "  " << t.label << ": " << t.demonstrations << " demonstrations, N_f = "
              << t.filter->f().n() << " of " << t.f_record.pool << ", N_h = " << t.filter->h().n()
              << " of " << t.h_record.pool << ", estimated step " << t.estimated_step_us << " us"
              << (t.cost_measured ? " (step cost measured on this machine)" : " (fixed step cost constants)") << "\n";
  if (const auto& r = file.recognizer) {
    std::cout << "  recognizer: " << r->tasks() << " tasks one-vs-rest, " << r->classifier(0).n()
              << " training windows, window " << r->window().nominal_seconds << " s nominal = path "
              << r->window().path_length << " " << b.human_unit << ", " << r->window().points
              << " points, log evidence";
    for (double e : rec.log_evidence) std::cout << " " << e;
    std::cout << "\n";
    if (!rec.selection.empty()) std::cout << "  recognizer settings " << rec.selection << "\n";
    if (!rec.no_later_window.empty()) std::cout << "  note: no later window: " << rec.no_later_window << "\n";
    if (rec.incomplete_windows > 0)
      std::cout << "  note: " << rec.incomplete_windows
                << " training streams are shorter than the recognizer's window path\n";
  } else {
    std::cout << "  recognizer: none ("
              << (b.tasks.size() < 2 ? "one task, nothing to recognise" : "--no-recognizer") << ")\n";
  }
  return 0;
}

}  // namespace

Runner add_train_command(CLI::App& app) {
  auto a = std::make_shared<TrainArgs>();
  CLI::App* c = app.add_subcommand(
      "train", "Train GP dynamics (f) and measurement (h) models from paired human/robot "
               "demonstrations (a manifest, docs/model.md) into one model file");
  c->add_option("manifest", a->manifest, "manifest JSON naming the CSV files, columns, tasks, period")
      ->required()
      ->check(CLI::ExistingFile);
  c->add_option("-o,--out", a->out, "model file to write (JSON)")->required();
  c->add_option("--state", a->state, "hidden state: positions or positions+velocities")
      ->check(CLI::IsMember({"positions", "positions+velocities"}));
  c->add_flag("!--no-phase", a->phase, "leave the normalised phase out of the state (default: in)");
  c->add_option("--style", a->style,
                "latent style coordinates in the state (docs/model.md \"Style state\"): 'auto' "
                "(default: one per 5 demonstrations of the smallest task, 1 to 8), a number, or 0 for "
                "none (the joints then follow increments of f; needs the phase, and adds its rate)");
  c->add_flag("--phase-rate", a->phase_rate, "with --style 0: also track the phase rate (a style state always does)");
  c->add_option("--budget-us", a->options.budget_us, "estimated time budget of one filter step [us]")
      ->check(CLI::PositiveNumber);
  c->add_option("--max-points", a->options.max_points, "upper bound on training points per GP")
      ->check(CLI::Range(10, 5000));
  c->add_option("--stride", a->options.stride, "filter step = stride x sampling period")
      ->check(CLI::Range(1, 1000));
  c->add_option("--gpmp-grid", a->options.gpmp.grid, "GPMP training phase grid (0: median length)")
      ->check(CLI::Range(0, 1000));
  c->add_option("--restarts", a->options.gp.restarts, "L-BFGS starts per GP output")
      ->check(CLI::Range(1, 5));
  CLI::Option* cost = c->add_option("--step-cost", a->step_cost,
                "how the budget turns into N: 'measure' (default: the task's step timed on this machine, "
                "docs/model.md \"Step cost\") or 'fixed' (the constants below, the same N on every machine)")
                          ->check(CLI::IsMember({"measure", "fixed"}));
  CLI::Option* flop = c->add_option("--ns-per-flop", a->options.cost.ns_per_flop,
                                    "fixed step cost model: ns per flop (implies --step-cost fixed)")
                          ->check(CLI::PositiveNumber);
  CLI::Option* nexp = c->add_option("--ns-per-exp", a->options.cost.ns_per_exp,
                                   "fixed step cost model: ns per exp (implies --step-cost fixed)")
                         ->check(CLI::PositiveNumber);
  c->add_flag("--shared-length-scales", a->options.shared_length_scales,
              "one length-scale vector for f's joints and one for h's outputs: one exponent matrix per GP and "
              "step instead of one per output pair, so the budget buys more points (docs/model.md \"Shared "
              "length-scales\")");
  c->add_flag("--sparse", a->options.sparse,
              "sparse f and h (FITC): the points the budget allows become inducing inputs conditioned on every "
              "grid point of every demonstration, at the step cost of those points (docs/model.md \"Sparse GP\")");
  c->add_option_function<std::vector<double>>(
       "--rate-range",
       [a](const std::vector<double>& v) {
         a->options.rate_range_lo = v[0];
         a->options.rate_range_hi = v[1];
       },
       "speeds to follow, LO HI x the demonstrations' mean (e.g. 0.5 2): widens the phase rate's "
       "prior (default: the demonstrations' spread; docs/model.md \"Rate invariance and calibration\")")
      ->expected(2);
  c->add_option("--progressive", a->options.progressive.max_steps,
                "progressive measurement update: at most N sub-updates when the belief is wide (1: the plain "
                "update; docs/filter.md \"Progressive update\"; stored in the model)")
      ->check(CLI::Range(1, 64));
  c->add_option("--progressive-ratio", a->options.progressive.ratio,
                "largest innovation / noise ratio one progressive sub-update takes (default 4)")
      ->check(CLI::PositiveNumber);
  c->add_option("--rate-noise", a->options.rate_noise,
                "the phase rate as a random walk, so the robot follows a person who changes speed: the rate's sd "
                "after one mean motion, x the demonstrations' mean rate (default 0.2; 0: the rate is constant "
                "within a motion; docs/model.md \"Phase rate as a random walk\"; stored in the model)")
      ->check(CLI::Range(0.0, 10.0));
  c->add_option("--rate-modes", a->options.rate_modes_walk,
                "an interacting multiple-model filter over the rate: a steady mode (--rate-noise) and a changing "
                "one whose walk is X (>= --rate-noise), weighed by how well each explains the person "
                "(default 0: one filter; docs/filter.md \"Rate modes\"; stored in the model)")
      ->check(CLI::Range(0.0, 10.0));
  c->add_option_function<std::vector<double>>(
       "--rate-modes-switch",
       [a](const std::vector<double>& v) {
         a->options.rate_modes_up = v[0];
         a->options.rate_modes_down = v[1];
       },
       "with --rate-modes: how often a person starts and ends a change of speed, UP DOWN per mean motion "
       "(default 1 4)")
      ->expected(2);
  c->add_flag("--advanced-phase", a->options.joints_at_advanced_phase,
              "f reads the phase already advanced by its rate: the joints answer for their own step's phase at "
              "any speed (docs/model.md \"Joints at the advanced phase\"; stored in the model)");
  add_recognizer_flags(c, a->recognizer, "recognizer-");
  c->add_flag("--no-recognizer", a->no_recognizer,
              "do not train the task recognizer (it is trained when the manifest has >= 2 tasks)");
  c->add_flag("--no-progress", a->no_progress, "no progress bar (it is off anyway when stderr is not a terminal)");
  return [a, cost, flop, nexp] {
    require(!(cost->count() > 0 && a->step_cost == "measure" && (flop->count() > 0 || nexp->count() > 0)),
            "--step-cost measure contradicts --ns-per-flop / --ns-per-exp (fixed constants)");
    a->options.measure_cost = a->step_cost == "measure" && flop->count() == 0 && nexp->count() == 0;
    a->command = "tandem train " + a->manifest + " -o " + a->out + " --state " + a->state +
                 (a->phase ? "" : " --no-phase") + " --style " + a->style +
                 (a->phase_rate ? " --phase-rate" : "") + " --budget-us " + std::to_string(a->options.budget_us) +
                 " --max-points " + std::to_string(a->options.max_points) + " --stride " +
                 std::to_string(a->options.stride);
    if (a->options.rate_range_hi > a->options.rate_range_lo)
      a->command += " --rate-range " + std::to_string(a->options.rate_range_lo) + " " + std::to_string(a->options.rate_range_hi);
    if (a->options.progressive.on())
      a->command += " --progressive " + std::to_string(a->options.progressive.max_steps) + " --progressive-ratio " +
                    std::to_string(a->options.progressive.ratio);
    a->command += " --rate-noise " + std::to_string(a->options.rate_noise);
    if (a->options.rate_modes_walk > 0)
      a->command += " --rate-modes " + std::to_string(a->options.rate_modes_walk) + " --rate-modes-switch " +
                    std::to_string(a->options.rate_modes_up) + " " + std::to_string(a->options.rate_modes_down);
    if (a->options.joints_at_advanced_phase) a->command += " --advanced-phase";
    if (a->no_recognizer) a->command += " --no-recognizer";
    if (a->options.shared_length_scales) a->command += " --shared-length-scales";
    if (a->options.sparse) a->command += " --sparse";
    a->command += a->options.measure_cost ? " --step-cost measure"
                                          : " --ns-per-flop " + std::to_string(a->options.cost.ns_per_flop) +
                                                " --ns-per-exp " + std::to_string(a->options.cost.ns_per_exp);
    return run_train(*a);
  };
}

}  // namespace tandem::cli
