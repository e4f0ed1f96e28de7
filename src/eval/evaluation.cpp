// `tandem evaluate`: the training settings, the parts it runs (paired_evaluation.cpp,
// maeda_evaluation.cpp) and the results as JSON and Markdown.
#include "tandem/eval/evaluation.hpp"

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "evaluation_internal.hpp"
#include "tandem/core/error.hpp"
#include "tandem/eval/online_harness.hpp"
#include "tandem/io/demonstration.hpp"
#include "tandem/model/training.hpp"

namespace tandem::eval {

model::TrainOptions evaluation_train_options(int max_points, int stride, double rate_modes_walk) {
  model::TrainOptions o;
  o.rate_modes_walk = rate_modes_walk;
  o.max_points = max_points;  // the default budget (2500 µs) fits every part's max_points
  o.stride = stride;
  o.gpmp.grid = 50;
  o.gpmp.restarts = 1;
  o.retrieval_points = 60;
  o.gp.restarts = 1;
  o.phase_rate = true;
  o.style = model::kStyleAuto;
  return o;
}

void episodes_to_demonstrations(const std::vector<Episode>& eps, const std::vector<std::string>& hn,
                                const std::vector<std::string>& rn, std::vector<io::Demonstration>& human,
                                std::vector<io::Demonstration>& robot) {
  human.clear();
  robot.clear();
  for (const Episode& e : eps) {
    io::Demonstration h, r;
    h.source = r.source = e.source;
    h.dofs = hn;
    r.dofs = rn;
    h.time = r.time = e.time;
    h.position = e.human;
    r.position = e.robot;
    h.velocity = io::estimate_velocity(e.time, e.human);  // as load_demonstration_csv does
    r.velocity = io::estimate_velocity(e.time, e.robot);
    human.push_back(std::move(h));
    robot.push_back(std::move(r));
  }
}

namespace detail {

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string every_stride(int stride) {
  return stride == 1 ? "every sample" : "every " + std::to_string(stride) + "th";
}

json metrics_json(const OnlineMetrics& m) {
  return json{{"rmse", m.rmse},
              {"max_jump", m.max_jump},
              {"truth_max_jump", m.truth_max_jump},
              {"mean_sq_jerk", m.mean_sq_jerk},
              {"truth_mean_sq_jerk", m.truth_mean_sq_jerk},
              {"coverage", m.coverage},
              {"nll", m.nll},
              {"us_per_update_mean", 1e6 * m.step_seconds_mean},
              {"us_per_update_max", 1e6 * m.step_seconds_max},
              {"steps", m.steps},
              {"episodes", m.episodes}};
}

json trace_json(const Episode& e, const std::vector<std::pair<std::string, EpisodeTrace>>& methods,
                int stride) {
  auto cols = [](const Eigen::MatrixXd& M) {
    json a = json::array();
    for (Eigen::Index c = 0; c < M.cols(); ++c) a.push_back(std::vector<double>(M.col(c).data(), M.col(c).data() + M.rows()));
    return a;
  };
  json j{{"episode", std::filesystem::path(e.source).filename().string()},
         {"stride", stride},
         {"time", std::vector<double>(e.time.data(), e.time.data() + e.time.size())},
         {"truth", cols(e.robot)},
         {"human", cols(e.human)}};
  for (const auto& [name, tr] : methods) j["methods"][name] = json{{"mean", cols(tr.mean)}, {"sd", cols(tr.sd)}};
  return j;
}

}  // namespace detail

using detail::Clock, detail::json, detail::Out, detail::PairedSet, detail::run_maeda, detail::run_paired,
    detail::run_speed_handover, detail::seconds_since;

namespace {

// ---------------------------------------------------------------------- UCI letters 'a' --

std::vector<Episode> load_uci_a(const std::string& path) {
  std::ifstream in(path);
  require(in.good(), "evaluate: cannot read " + path);
  std::string line;
  auto chomp = [](std::string& l) {
    if (!l.empty() && l.back() == '\r') l.pop_back();
  };
  std::getline(in, line);
  chomp(line);
  require(line == "demo,k,x,y", "evaluate: " + path + ": expected the header demo,k,x,y");
  std::map<int, std::vector<std::array<double, 2>>> by;
  int lineno = 1;
  while (std::getline(in, line)) {
    ++lineno;
    chomp(line);
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::string c[4];
    for (auto& s : c) require(static_cast<bool>(std::getline(ss, s, ',')), "evaluate: " + path + ":" + std::to_string(lineno) + ": 4 fields expected");
    try {
      by[std::stoi(c[0])].push_back({std::stod(c[2]), std::stod(c[3])});
    } catch (const std::exception&) {
      throw Error("evaluate: " + path + ":" + std::to_string(lineno) + ": not a number");
    }
  }
  std::vector<Episode> out;
  for (const auto& [d, xy] : by) {
    const int T = static_cast<int>(xy.size());
    Episode e;
    e.source = path + "#demo" + std::to_string(d);
    e.time = Eigen::VectorXd::LinSpaced(T, 0.0, T - 1.0);
    e.human.resize(T, 1);
    e.robot.resize(T, 1);
    for (int k = 0; k < T; ++k) {
      require(std::isfinite(xy[static_cast<size_t>(k)][0]) && std::isfinite(xy[static_cast<size_t>(k)][1]),
              "evaluate: " + path + ": non-finite value");
      e.human(k, 0) = xy[static_cast<size_t>(k)][0];
      e.robot(k, 0) = xy[static_cast<size_t>(k)][1];
    }
    out.push_back(std::move(e));
  }
  return out;
}

std::string fmt(double v, const char* f = "%.4f") {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

}  // namespace

std::string EvaluationOptions::validate() const {
  filter::InnovationGate gate;  // the gate's own checks of the two settings
  gate.false_alarm = gate_false_alarm;
  gate.phase_slip = gate_phase_slip;
  if (const std::string e = gate.validate(); !e.empty()) return "the innovation gate's " + e;
  if (letters_train < 2 || letters_test < 1 || letters_train + letters_test > 50)
    return "letters: need ≥ 2 training and ≥ 1 test pairs, at most 50 in all";
  for (int s : strides)
    if (s < 1) return "strides must be ≥ 1";
  for (double v : speeds)
    if (!(std::isfinite(v) && v > 0)) return "speeds must be positive";
  if (warp_stride < 1) return "warp stride must be ≥ 1";
  for (double v : speed_constants)
    if (!(std::isfinite(v) && v > 0)) return "speed constants must be positive";
  for (int s : speed_strides)
    if (s < 1) return "speed strides must be ≥ 1";
  if (speed_handover_demos < 3) return "speed_handover_demos must be ≥ 3";
  if (speed_maeda_demos < 0 || speed_maeda_demos == 1 || speed_maeda_demos == 2) return "speed_maeda_demos must be 0 or ≥ 3";
  if (!(drop_fraction >= 0 && drop_fraction < 1)) return "drop fraction must be in [0, 1)";
  for (double k : noise_levels)
    if (!(std::isfinite(k) && k >= 0)) return "noise levels must be ≥ 0";
  if (maeda_folds < 0) return "maeda folds must be ≥ 0";
  for (double f : fractions)
    if (!(f > 0 && f <= 1)) return "fractions must be in (0, 1]";
  if (letters_points < 10 || maeda_points < 10) return "points must be ≥ 10";
  if (letters_filter_stride < 1 || maeda_filter_stride < 1) return "filter strides must be ≥ 1";
  if (strides.empty()) return "need at least one stride";
  if (!(smoother_decay >= 0 && smoother_decay < 1)) return "smoother decay must be in [0, 1)";
  return {};
}

json run_evaluation(const EvaluationOptions& o, const std::function<void(const std::string&)>& log) {
  const std::string bad = o.validate();
  require(bad.empty(), "evaluate: " + bad);
  Out out;
  out.log = log;
  const auto t0 = Clock::now();
  if (o.letters || o.warp || o.degraded || o.speed) {
    const std::string dir = o.shared_data_dir + "/thejose5_letters/a_b_pairs";
    require(std::filesystem::is_directory(dir), "evaluate: letters folder not found: " + dir);
    PairedSet set;
    set.part = "letters";
    set.sample_s = 0.01;  // the rate tandem's manifests assume (the data set states none)
    set.hnames = {"b_x", "b_y"};
    set.rnames = {"a_x", "a_y"};
    set.train = load_episodes(letter_pair_files(dir, 1, o.letters_train), set.hnames, set.rnames);
    set.test = load_episodes(letter_pair_files(dir, o.letters_train + 1, o.letters_train + o.letters_test), set.hnames,
                             set.rnames);
    EvaluationOptions lo = o;
    if (!o.letters) lo.strides.clear();  // letters rows only when asked
    const auto t1 = Clock::now();
    run_paired(set, lo, o.warp, o.degraded, out, o.speed);
    out.timing["letters_warp_degraded_s"] = seconds_since(t1);
  }
  if (o.maeda || o.speed) {
    const std::string dir = o.shared_data_dir + "/maeda_handover_3task";
    require(std::filesystem::is_directory(dir), "evaluate: Maeda folder not found: " + dir);
    run_maeda(dir, o, out);
  }
  if (o.speed) run_speed_handover(o, out);
  if (o.uci) {
    const auto t1 = Clock::now();
    const std::vector<Episode> all = load_uci_a(o.data_dir + "/uci_chartraj/mrfdepth_a_first50.csv");
    require(all.size() >= 50, "evaluate: the UCI file has fewer than 50 letters");
    PairedSet set;
    set.part = "uci";
    set.sample_s = 0.005;  // 200 Hz (data/README.md)
    set.hnames = {"x"};
    set.rnames = {"y"};
    set.train.assign(all.begin(), all.begin() + o.letters_train);
    set.test.assign(all.begin() + o.letters_train, all.begin() + o.letters_train + o.letters_test);
    run_paired(set, o, false, false, out);
    out.timing["uci_s"] = seconds_since(t1);
  }
  out.timing["total_s"] = seconds_since(t0);
  json settings{{"letters_train", o.letters_train}, {"letters_test", o.letters_test}, {"strides", o.strides},
                {"speeds", o.speeds}, {"warp_stride", o.warp_stride}, {"speed_constants", o.speed_constants},
                {"speed_profiles", o.speed_profiles}, {"speed_strides", o.speed_strides}, {"drop_fraction", o.drop_fraction},
                {"noise_levels", o.noise_levels}, {"maeda_folds", o.maeda_folds}, {"fractions", o.fractions},
                {"recognizer_point_fills", o.recognizer_point_fills},
                {"recognizer_partial_classifiers", o.recognizer_partial_classifiers},
                {"recognizer_later_window", o.recognizer_later_window},
                {"letters_points", o.letters_points}, {"maeda_points", o.maeda_points},
                {"letters_filter_stride", o.letters_filter_stride}, {"maeda_filter_stride", o.maeda_filter_stride},
                {"seed", o.seed}, {"band", "95 % (1.96 sd)"},
                {"noise_definition", "sigma_H: the iProMP fit's pooled ridge residual per human DoF"}};
  return json{{"tool", "tandem evaluate"}, {"settings", settings}, {"rows", out.rows},
              {"recognition", out.recognition}, {"maeda_observed_fraction", out.observed_fraction},
              {"speed_targets", out.speed_targets}, {"figures", out.figures}, {"timing", out.timing}};
}

std::string evaluation_markdown(const json& r) {
  std::ostringstream md;
  auto table = [&](const std::string& part, const std::string& title) {
    bool any = false;
    for (const auto& row : r.at("rows"))
      if (row.at("part") == part) any = true;
    if (!any) return;
    md << "### " << title << "\n\n"
       << "| condition | method | RMSE | largest jump (truth) | mean sq. jerk (truth) | 95 % coverage | NLL | µs / update |\n"
       << "|---|---|---|---|---|---|---|---|\n";
    for (const auto& row : r.at("rows")) {
      if (row.at("part") != part) continue;
      const auto& m = row.at("metrics");
      md << "| " << row.at("condition").get<std::string>() << " | " << row.at("method").get<std::string>() << " | "
         << fmt(m.at("rmse")) << " | " << fmt(m.at("max_jump")) << " (" << fmt(m.at("truth_max_jump")) << ") | "
         << fmt(m.at("mean_sq_jerk"), "%.2e") << " (" << fmt(m.at("truth_mean_sq_jerk"), "%.2e") << ") | "
         << fmt(m.at("coverage"), "%.3f") << " | " << fmt(m.at("nll"), "%.2f") << " | "
         << fmt(m.at("us_per_update_mean"), "%.0f") << " |\n";
    }
    md << "\n";
  };
  md << "## tandem evaluate: results\n\n";
  table("letters", "Letters b → a (pairs 1–40 train, 41–50 test), online");
  table("warp", "Time warp (test humans and ground truth resampled)");
  table("speed", "Speed: constant speeds and speeds changing within the motion (test humans and ground truth resampled)");
  if (r.contains("speed_targets") && !r.at("speed_targets").empty()) {
    md << "### Speed targets: tandem's RMSE ÷ max(its own 1× RMSE, iProMP told the true progress), "
          "target ≤ 1.25, coverage in [0.90, 0.98]\n\n"
       << "| set | profile | observed | tandem RMSE | own 1× | true progress | ratio | coverage | met |\n"
       << "|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& t : r.at("speed_targets"))
      md << "| " << t.at("set").get<std::string>() << " | " << t.at("profile").get<std::string>() << " | "
         << detail::every_stride(t.at("stride").get<int>())
         << " | " << fmt(t.at("rmse")) << " | " << fmt(t.at("own_1x_rmse")) << " | " << fmt(t.at("true_progress_rmse"))
         << " | " << fmt(t.at("ratio"), "%.2f") << " | " << fmt(t.at("coverage"), "%.3f") << " | "
         << (t.at("met").get<bool>() ? "yes" : "**no**") << " |\n";
    md << "\n";
  }
  table("degraded", "Dropouts and sensor noise (every sample due)");
  table("maeda", "Maeda 3-task hand-overs, leave-one-out, joints [rad]");
  if (!r.at("recognition").empty()) {
    md << "### Maeda task recognition, leave-one-out, from the first part of the motion\n\n"
       << "| fraction observed | tandem argmax | tandem decision (right / unknown / wrong) | iProMP (likelihood) |\n"
       << "|---|---|---|---|\n";
    for (const auto& x : r.at("recognition")) {
      const int n = x.at("demonstrations");
      const auto& t = x.at("tandem");
      md << "| " << fmt(100 * x.at("fraction").get<double>(), "%.0f") << " % | " << t.at("argmax").get<int>() << " / " << n
         << " | " << t.at("decided_right").get<int>() << " / " << t.at("unknown").get<int>() << " / "
         << t.at("decided_wrong").get<int>() << " | " << x.at("iProMP").at("argmax").get<int>() << " / " << n << " |\n";
    }
    md << "\n";
  }
  if (r.contains("maeda_observed_fraction") && !r.at("maeda_observed_fraction").empty()) {
    md << "### Maeda hand-overs, leave-one-out, human seen over the first part of the motion only\n\n"
       << "Joint RMSE [rad] over the whole motion and over the unobserved rest (the method predicts it).\n\n"
       << "| fraction observed | tandem, whole | tandem, rest | iProMP, whole | iProMP, rest |\n"
       << "|---|---|---|---|---|\n";
    for (const auto& x : r.at("maeda_observed_fraction"))
      md << "| " << fmt(100 * x.at("fraction").get<double>(), "%.0f") << " % | " << fmt(x.at("tandem").at("rmse_whole"))
         << " | " << fmt(x.at("tandem").at("rmse_rest")) << " | " << fmt(x.at("iProMP").at("rmse_whole")) << " | "
         << fmt(x.at("iProMP").at("rmse_rest")) << " |\n";
    md << "\n";
  }
  table("uci", "UCI letters 'a' (data/uci_chartraj/mrfdepth_a_first50.csv): human x → robot y");
  md << "Timing [s]: " << r.at("timing").dump() << "\n";
  return md.str();
}

void write_evaluation(const json& result, const std::string& dir) {
  std::filesystem::create_directories(dir);
  {
    std::ofstream f(dir + "/evaluation.json");
    require(f.good(), "evaluate: cannot write " + dir + "/evaluation.json");
    f << result.dump(1) << "\n";
    require(f.good(), "evaluate: writing " + dir + "/evaluation.json failed");
  }
  std::ofstream f(dir + "/evaluation.md");
  require(f.good(), "evaluate: cannot write " + dir + "/evaluation.md");
  f << evaluation_markdown(result);
  require(f.good(), "evaluate: writing " + dir + "/evaluation.md failed");
}

}  // namespace tandem::eval
