// `tandem recognizer-train`: train a task recognizer from per-task human CSVs into a JSON file.
// `tandem recognize`: run a human CSV through a recognizer JSON file; per-step probabilities
// and decisions to CSV, the final decision to stdout. (The model bundle will embed the same
// JSON object; see docs/recognition.md.)
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <nlohmann/json.hpp>
#include <sstream>

#include "commands.hpp"
#include "recognizer_flags.hpp"
#include "tandem/core/error.hpp"
#include "tandem/core/json_reader.hpp"
#include "tandem/io/demonstration.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/recognise/model_file.hpp"
#include "tandem/recognise/novelty_monitor.hpp"
#include "tandem/recognise/recognizer_json.hpp"
#include "tandem/recognise/task_recognizer.hpp"

namespace tandem::cli {
namespace {

using namespace tandem::recognise;

void add_schema_options(CLI::App* c, io::CsvSchema& s) {
  c->add_option("--columns", s.position_columns, "observation (human) columns, e.g. human_x,human_y,human_z")
      ->required()
      ->delimiter(',');
  c->add_option("--time-column", s.time_column, "time column [s]");
  c->add_option("--period", s.sampling_period, "sampling period [s] when there is no time column")
      ->check(CLI::PositiveNumber);
}

struct TrainArgs {
  io::CsvSchema schema;
  std::vector<std::string> tasks;  // NAME=file,file,...
  RecognizerFlags flags;
  std::string out;
};

int run_train(TrainArgs& a) {
  std::vector<TaskData> tasks;
  for (const std::string& spec : a.tasks) {
    const auto eq = spec.find('=');
    require(eq != std::string::npos && eq > 0 && eq + 1 < spec.size(),
            "--task must be NAME=file1,file2,... (got '" + spec + "')");
    TaskData t{spec.substr(0, eq), {}};
    std::vector<std::string> files;
    std::string rest = spec.substr(eq + 1), f;
    std::stringstream ss(rest);
    while (std::getline(ss, f, ','))
      if (!f.empty()) files.push_back(f);
    t.demos = io::load_demonstrations(files, a.schema);
    tasks.push_back(std::move(t));
  }
  RecognizerTrainReport rep;
  const TaskRecognizer m = train_task_recognizer(tasks, a.flags.resolved(), &rep);
  std::ofstream out(a.out);
  require(static_cast<bool>(out), "cannot write '" + a.out + "'");
  out << nlohmann::json(m).dump(1) << "\n";
  require(static_cast<bool>(out), "error while writing '" + a.out + "'");
  std::cout << "recognizer-train: " << m.tasks() << " tasks, " << m.classifier(0).n()
            << " training windows, window " << m.window().nominal_seconds << " s nominal = path "
            << m.window().path_length << ", " << m.window().points << " points -> " << a.out << "\n";
  for (int c = 0; c < m.tasks(); ++c)
    std::cout << "  " << m.task_names()[static_cast<size_t>(c)] << ": log evidence "
              << rep.log_evidence[static_cast<size_t>(c)] << "\n";
  if (!rep.selection.empty()) std::cout << "  settings " << rep.selection << "\n";
  if (!rep.no_later_window.empty()) std::cout << "  note: no later window: " << rep.no_later_window << "\n";
  if (rep.incomplete_windows > 0)
    std::cout << "  note: " << rep.incomplete_windows
              << " training streams are shorter than the window path\n";
  return 0;
}

struct RecognizeArgs {
  io::CsvSchema schema;
  std::string recognizer, file, out;
  double threshold = -1.0, release = -1.0, min_progress = -1.0;
};

int run_recognize(const RecognizeArgs& a) {
  const nlohmann::json j = read_json_file(a.recognizer, "recognizer");
  // A model bundle (tandem train) carries its recognizer; a plain recognizer file is one.
  const bool bundle = j.is_object() && j.value("format", std::string()) == "tandem-model";
  std::shared_ptr<const TaskRecognizer> from_bundle;
  ModelFile file;
  if (bundle) {
    file = model_from_json(JsonReader(j, "model file", a.recognizer));
    from_bundle = file.recognizer;
    require(from_bundle != nullptr, "'" + a.recognizer + "' is a model without a task recognizer");
  }
  TaskRecognizer m = bundle ? *from_bundle : recognizer_from_json(JsonReader(j, "recognizer", a.recognizer));
  DecisionRule rule = m.rule();
  if (a.threshold >= 0.0) rule.threshold = a.threshold;
  if (a.release >= 0.0) rule.release = a.release;
  if (a.min_progress >= 0.0) rule.min_progress = a.min_progress;
  m = m.with_rule(rule);
  io::CsvSchema schema = a.schema;
  schema.min_samples = 3;  // the loader's minimum; the recognizer itself needs 2
  const io::Demonstration d = io::load_demonstration_csv(a.file, schema);
  require(d.n_dof() == m.window().channels,
          "'" + a.file + "' gives " + std::to_string(d.n_dof()) + " columns, the recognizer expects " +
              std::to_string(m.window().channels));
  Eigen::MatrixXd per;
  Eigen::VectorXi dec;
  const RecognizerWorkspace ws = recognise_stream(m, d.position, &per, &dec);
  // A model file has the tasks' filters: the novelty test applies (its decision is the outcome).
  NoveltyTrace nov;
  if (bundle) {
    nov = novelty_stream(file.bundle, m, d);
    dec = nov.decision;
  }
  auto name = [&](int c) { return c == kUnknownTask ? std::string("unknown") : m.task_names()[static_cast<size_t>(c)]; };
  if (!a.out.empty()) {
    std::ofstream out(a.out);
    require(static_cast<bool>(out), "cannot write '" + a.out + "'");
    out << std::setprecision(10) << "k,time_s";
    for (const auto& n : m.task_names()) out << ",eta_" << n;
    if (bundle) {
      for (const auto& n : m.task_names()) out << ",novelty_" << n;
      for (const auto& n : m.task_names()) out << ",margin_" << n;
    }
    out << ",decision\n";
    for (Eigen::Index k = 0; k < per.rows(); ++k) {
      out << k << "," << d.time(k);
      for (int c = 0; c < m.tasks(); ++c) out << "," << per(k, c);
      if (bundle) {
        for (int c = 0; c < m.tasks(); ++c) out << "," << nov.average(k, c);
        for (int c = 0; c < m.tasks(); ++c) out << "," << nov.margin(k, c);
      }
      out << "," << name(dec(k)) << "\n";
    }
    require(static_cast<bool>(out), "error while writing '" + a.out + "'");
  }
  const Eigen::Index last = dec.size() - 1;
  std::cout << "decision: " << name(dec(last)) << " (window " << std::setprecision(3)
            << 100.0 * ws.tracker.progress(m.window()) << " % full)\n";
  if (bundle)
    for (int c = 0; c < m.tasks(); ++c)
      std::cout << "  " << m.task_names()[static_cast<size_t>(c)] << ": novelty " << nov.average(last, c)
                << (nov.average(last, c) <= nov.threshold ? " <= " : " > ") << nov.threshold
                << (nov.average(last, c) <= nov.threshold ? " (its filter explains the motion)\n"
                                                          : " (its filter does not explain the motion)\n");
  for (int c = 0; c < m.tasks(); ++c)
    std::cout << "  " << m.task_names()[static_cast<size_t>(c)] << ": eta " << ws.probability(c)
              << " (one-vs-rest), normalised " << ws.distribution(c) << "\n";
  return 0;
}

}  // namespace

Runner add_recognizer_train_command(CLI::App& app) {
  auto a = std::make_shared<TrainArgs>();
  CLI::App* c = app.add_subcommand(
      "recognizer-train", "Train a task recognizer (one Laplace GP classifier per task) from human "
                          "observation CSVs and write it as JSON");
  c->add_option("--task", a->tasks, "NAME=file1,file2,... (repeat once per task, at least 2)")
      ->required()
      ->take_all();
  add_schema_options(c, a->schema);
  add_recognizer_flags(c, a->flags, "");
  c->add_option("-o,--out", a->out, "output recognizer JSON")->required();
  return [a] { return run_train(*a); };
}

Runner add_recognize_command(CLI::App& app) {
  auto a = std::make_shared<RecognizeArgs>();
  CLI::App* c = app.add_subcommand(
      "recognize", "Run a human observation CSV through a task recognizer JSON: per-step "
                   "probabilities and decisions (CSV), final decision (stdout)");
  c->add_option("file", a->file, "human observation CSV")->required()->check(CLI::ExistingFile);
  c->add_option("--recognizer", a->recognizer,
                "recognizer JSON (tandem recognizer-train), or a model file with one (tandem train)")
      ->required()
      ->check(CLI::ExistingFile);
  add_schema_options(c, a->schema);
  c->add_option("--threshold", a->threshold, "override the decision threshold");
  c->add_option("--release", a->release, "override the hysteresis release level");
  c->add_option("--min-progress", a->min_progress, "override the minimum window fill");
  c->add_option("-o,--out", a->out, "per-step CSV: k,time_s,eta_<task>...,decision");
  return [a] { return run_recognize(*a); };
}

}  // namespace tandem::cli
