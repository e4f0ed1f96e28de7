// `tandem evaluate`: tandem's filter and the iProMP baseline on the recorded data sets, online,
// side by side (issue 8; docs/evaluation.md). The work is tandem::eval::run_evaluation; this
// front end only maps flags to its options, writes the tables and asks the Python client to
// draw the figures.
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "gate_flags.hpp"
#include "tandem/core/error.hpp"
#include "tandem/eval/evaluation.hpp"

namespace tandem::cli {
namespace {

struct EvaluateArgs {
  eval::EvaluationOptions o;
  transport::DaemonConfig daemon;  ///< only its gate_* settings: the flags of tandemd's gate (gate_flags.hpp)
  std::string out = "out/evaluation";
  std::vector<std::string> only;
  bool quick = false, plots = true;
  std::string python = "python3";
};

std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

int run_evaluate(EvaluateArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  eval::EvaluationOptions& o = a.o;
  o.gate_false_alarm = a.daemon.gate_false_alarm;
  o.gate_phase_slip = a.daemon.gate_phase_slip;
  if (!a.only.empty()) {
    o.letters = o.warp = o.degraded = o.maeda = o.uci = o.speed = false;
    for (const std::string& p : a.only) {
      if (p == "letters") o.letters = true;
      else if (p == "warp") o.warp = true;
      else if (p == "speed") o.speed = true;
      else if (p == "degraded") o.degraded = true;
      else if (p == "maeda") o.maeda = true;
      else if (p == "uci") o.uci = true;
      else throw Error("--only: unknown part '" + p + "' (letters, warp, speed, degraded, maeda, uci)");
    }
  }
  if (a.quick) {  // a tiny subset: the end-to-end check, not the evaluation
    o.letters_train = 8;
    o.letters_test = 2;
    o.strides = {1, 5};
    o.speeds = {1.0, 2.0};
    o.speed_constants = {0.5, 2.0};
    o.speed_strides = {5};
    o.speed_handover_demos = 6;  // 4 train, 2 test per task
    o.speed_maeda_demos = 6;     // 4 train, 2 test per task
    o.noise_levels = {1.0};
    o.maeda_folds = 1;
    o.fractions = {0.3, 1.0};
    o.letters_points = 40;
    o.maeda_points = 30;
  }
  const nlohmann::json r = eval::run_evaluation(o, [](const std::string& s) { std::cout << s << "\n" << std::flush; });
  eval::write_evaluation(r, a.out);
  std::cout << "tables: " << a.out << "/evaluation.md, " << a.out << "/evaluation.json\n";
  int rc = 0;
  if (a.plots) {
    const char* pp = std::getenv("PYTHONPATH");
    const std::string cmd = "PYTHONPATH=" + quoted(std::string(TANDEM_PYTHON_CLIENT_DIR) + (pp ? ":" + std::string(pp) : "")) +
                            " " + a.python + " -m tandem_client plot-evaluation " + quoted(a.out + "/evaluation.json") +
                            " -o " + quoted(a.out + "/figures");
    if (std::system(cmd.c_str()) != 0) {
      std::cerr << "tandem: error: drawing the figures failed (" << cmd << ")\n";
      rc = 1;
    } else {
      std::cout << "figures: " << a.out << "/figures/*.svg\n";
    }
  }
  std::cout << "evaluation took "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() << " s\n";
  return rc;
}

}  // namespace

Runner add_evaluate_command(CLI::App& app) {
  auto a = std::make_shared<EvaluateArgs>();
  CLI::App* c = app.add_subcommand(
      "evaluate", "tandem's filter and the iProMP baseline online on recorded data: tables and figures");
  c->add_option("--shared-data", a->o.shared_data_dir, "folder of the unlicensed data sets (letters, Maeda)")
      ->default_val("../shared/data");
  c->add_option("--data", a->o.data_dir, "the repository's data folder (UCI letters)")->default_val("data");
  c->add_option("-o,--out", a->out, "output folder")->default_val("out/evaluation");
  c->add_option("--only", a->only, "parts to run: letters, warp, speed, degraded, maeda, uci (default: all)")
      ->delimiter(',');
  c->add_flag("--quick", a->quick, "a tiny subset of every part (a smoke test, not the evaluation)");
  c->add_flag("!--no-plots", a->plots, "do not draw the SVG figures");
  c->add_option("--python", a->python, "Python interpreter for the figures")->default_val("python3");
  c->add_option("--seed", a->o.seed, "seed of the dropouts and the noise")->default_val(1);
  c->add_option("--rate-modes", a->o.rate_modes_walk,
                "train every tandem model with rate modes of this changing walk (tandem train --rate-modes; "
                "default 0: one filter)")
      ->check(CLI::Range(0.0, 10.0));
  c->add_flag("--recognizer-point-fills", a->o.recognizer_point_fills,
              "Maeda task recognition: also train the recognizer on each stream's beginning at its window's "
              "feature points (tandem recognizer-train --point-fills)");
  c->add_flag("--recognizer-partial-classifiers", a->o.recognizer_partial_classifiers,
              "Maeda task recognition: a second set of classifiers for partly filled windows (tandem "
              "recognizer-train --partial-classifiers)");
  c->add_option("--recognizer-later-window", a->o.recognizer_later_window,
                "Maeda task recognition: the recognizer's later window (tandem recognizer-train --later-window; 0: "
                "none)")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  // Every tandem predictor's innovation gate (EvaluationOptions::gate_*).
  add_gate_flags(c, a->daemon, {"gate_false_alarm", "gate_phase_slip"});
  return [a] { return run_evaluate(*a); };
}

}  // namespace tandem::cli
