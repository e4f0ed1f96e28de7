// Task recognition end to end: Maeda's 3-task hand-over data (leave-one-out from the first
// 30 % of the human motion, and the same decision at 0.5× and 2× speed), letters as tasks
// (unseen letters come out "unknown"), the decision rule, JSON round trip and validation, and
// bad inputs that must change nothing.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "tandem/core/error.hpp"
#include "tandem/recognise/recognizer_json.hpp"
#include "tandem/recognise/task_recognizer.hpp"
#include "test_util.hpp"

namespace {

using namespace tandem::recognise;
using tandem::io::CsvSchema;
using tandem::io::Demonstration;

// file → column value of an index.csv (first column = file name).
std::vector<std::pair<std::string, std::string>> read_index(const std::string& path, int column) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::pair<std::string, std::string>> out;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string cell;
    std::vector<std::string> cells;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (static_cast<int>(cells.size()) > column) out.emplace_back(cells[0], cells[static_cast<size_t>(column)]);
  }
  return out;
}

struct Labelled {
  std::string task;
  Demonstration demo;
};

std::vector<Labelled> load_maeda(const std::string& dir) {
  CsvSchema s;
  s.position_columns = {"human_x", "human_y", "human_z"};
  s.sampling_period = 0.01;  // not stated by the data set; the fraction window does not use it
  std::vector<Labelled> out;
  for (const auto& [file, task] : read_index(dir + "/index.csv", 1))
    out.push_back({"task" + task, tandem::io::load_demonstration_csv(dir + "/" + file, s)});
  return out;
}

std::vector<TaskData> group(const std::vector<Labelled>& all, const std::vector<bool>& use) {
  std::vector<TaskData> tasks;
  for (size_t i = 0; i < all.size(); ++i) {
    if (!use[i]) continue;
    auto it = std::find_if(tasks.begin(), tasks.end(), [&](const TaskData& t) { return t.name == all[i].task; });
    if (it == tasks.end()) {
      tasks.push_back({all[i].task, {}});
      it = tasks.end() - 1;
    }
    it->demos.push_back(all[i].demo);
  }
  std::sort(tasks.begin(), tasks.end(), [](const TaskData& a, const TaskData& b) { return a.name < b.name; });
  return tasks;
}

using tandem::test::resample_rows;

Eigen::MatrixXd every_second(const Eigen::MatrixXd& P) {
  Eigen::MatrixXd Q((P.rows() + 1) / 2, P.cols());
  for (Eigen::Index k = 0; k < Q.rows(); ++k) Q.row(k) = P.row(2 * k);
  return Q;
}

int argmax(const Eigen::VectorXd& v) {
  Eigen::Index i = 0;
  v.maxCoeff(&i);
  return static_cast<int>(i);
}

std::string shared(const std::string& sub) {
  const std::string root = tandem::test::shared_data_dir();
  if (root.empty() || !std::filesystem::is_directory(root + "/" + sub)) return "";
  return root + "/" + sub;
}

// A small synthetic 2-task problem: task "x" moves along +x, task "y" along +y, with
// different speeds and a little noise; 2-D observations.
std::vector<TaskData> synthetic_tasks(unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<TaskData> tasks{{"x", {}}, {"y", {}}};
  for (int c = 0; c < 2; ++c)
    for (int r = 0; r < 6; ++r) {
      const int T = 60 + 10 * r;
      Demonstration d;
      d.source = "synthetic";
      d.dofs = {"a", "b"};
      d.time = Eigen::VectorXd::LinSpaced(T, 0.0, 0.01 * (T - 1));
      d.position.resize(T, 2);
      const double bend = 0.2 * n(rng);
      for (int k = 0; k < T; ++k) {
        const double s = static_cast<double>(k) / (T - 1);
        const double along = s, across = bend * s * s + 0.01 * n(rng);
        d.position.row(k) = c == 0 ? Eigen::RowVector2d(along, across) : Eigen::RowVector2d(across, along);
      }
      d.velocity = Eigen::MatrixXd::Zero(T, 2);
      tasks[static_cast<size_t>(c)].demos.push_back(d);
    }
  return tasks;
}

const TaskRecognizer& synthetic_model() {
  static const TaskRecognizer m = train_task_recognizer(synthetic_tasks(1));
  return m;
}

}  // namespace

// ------------------------------------------------------------------ Maeda 3-task hand-over --

TEST(RecogniseMaeda, LeaveOneOutFromTheFirst30PercentOfTheHumanMotion) {
  const std::string dir = shared("maeda_handover_3task");
  if (dir.empty()) GTEST_SKIP() << "../shared/data/maeda_handover_3task not found; this test needs it";
  const auto all = load_maeda(dir);
  ASSERT_EQ(all.size(), 45u);
  int correct = 0, decided_right = 0, decided_wrong = 0, unknown = 0;
  std::map<std::string, std::vector<Eigen::VectorXd>> by_task;
  std::vector<std::string> names;
  std::ostringstream csv;
  csv << "demo,true_task,p_task1,p_task2,p_task3,argmax,decision,window_progress\n";
  for (size_t i = 0; i < all.size(); ++i) {
    std::vector<bool> use(all.size(), true);
    use[i] = false;
    const auto tasks = group(all, use);
    const TaskRecognizer model = train_task_recognizer(tasks);
    names = model.task_names();
    const Eigen::MatrixXd& P = all[i].demo.position;
    const int n30 = static_cast<int>(std::lround(0.3 * P.rows()));
    const RecognizerWorkspace ws = recognise_stream(model, P.topRows(n30));
    const int truth = model.task_index(all[i].task);
    correct += argmax(ws.probability) == truth;
    if (ws.decision == kUnknownTask) ++unknown;
    else if (ws.decision == truth) ++decided_right;
    else ++decided_wrong;
    by_task[all[i].task].push_back(ws.probability);
    csv << all[i].demo.source.substr(all[i].demo.source.rfind('/') + 1) << "," << all[i].task << ","
        << ws.probability(0) << "," << ws.probability(1) << "," << ws.probability(2) << ","
        << names[static_cast<size_t>(argmax(ws.probability))] << ","
        << (ws.decision == kUnknownTask ? "unknown" : names[static_cast<size_t>(ws.decision)]) << ","
        << ws.tracker.progress(model.window()) << "\n";
  }
  std::printf("Maeda 3-task leave-one-out, first 30 %% of the wrist motion: argmax correct %d / 45; "
              "decision (threshold 0.6, release 0.55): %d right, %d unknown, %d wrong\n",
              correct, decided_right, unknown, decided_wrong);
  std::printf("per true task: mean +- sd of eta_c (one-vs-rest, not summing to 1), Fig. 9 style\n");
  for (const auto& [task, ps] : by_task) {
    std::printf("  %s (%2zu demos):", task.c_str(), ps.size());
    for (int c = 0; c < 3; ++c) {
      double m = 0, s = 0;
      for (const auto& p : ps) m += p(c);
      m /= ps.size();
      for (const auto& p : ps) s += (p(c) - m) * (p(c) - m);
      s = std::sqrt(s / (ps.size() - 1));
      std::printf("  eta_%s %.3f +- %.3f", names[static_cast<size_t>(c)].c_str(), m, s);
    }
    std::printf("\n");
  }
  if (const char* out = std::getenv("TANDEM_RECOGNITION_CSV")) {
    std::ofstream(out) << csv.str();
    std::printf("per-demo probabilities written to %s\n", out);
  }
  EXPECT_GE(correct, 43);
  EXPECT_LE(decided_wrong, 2);
}

TEST(RecogniseMaeda, SameDecisionAtHalfAndDoubleSpeed) {
  const std::string dir = shared("maeda_handover_3task");
  if (dir.empty()) GTEST_SKIP() << "../shared/data/maeda_handover_3task not found; this test needs it";
  const auto all = load_maeda(dir);
  // The data set's suggested split: demos 1–11 / 1–15 / 1–9 train, the rest test.
  std::vector<bool> train(all.size());
  std::map<std::string, int> count;
  const std::map<std::string, int> n_train{{"task1", 11}, {"task2", 15}, {"task3", 9}};
  for (size_t i = 0; i < all.size(); ++i) train[i] = ++count[all[i].task] <= n_train.at(all[i].task);
  const TaskRecognizer model = train_task_recognizer(group(all, train));
  std::printf("Maeda recognizer JSON (3 tasks, %d streams): %zu bytes\n", model.classifier(0).n(),
              nlohmann::json(model).dump().size());
  int tested = 0, same = 0, right = 0;
  double max_deta = 0.0;
  for (size_t i = 0; i < all.size(); ++i) {
    if (train[i]) continue;
    const Eigen::MatrixXd& P = all[i].demo.position;  // 300 samples
    const Eigen::MatrixXd slow = resample_rows(P, 2 * static_cast<int>(P.rows()) - 1);  // 0.5×
    const Eigen::MatrixXd fast = every_second(P);                                   // 2×
    // The whole stream (the window completes) and the first 30 % of the motion.
    for (bool first30 : {false, true}) {
      // The same motion in each: up to sample 90 of the original (= 180 slow, 45 fast).
      const auto head = [&](const Eigen::MatrixXd& Q, Eigen::Index rows) {
        return first30 ? Eigen::MatrixXd(Q.topRows(rows)) : Q;
      };
      const RecognizerWorkspace w1 = recognise_stream(model, head(P, 91));
      const RecognizerWorkspace ws = recognise_stream(model, head(slow, 181));
      const RecognizerWorkspace wf = recognise_stream(model, head(fast, 46));
      ++tested;
      same += w1.decision == ws.decision && w1.decision == wf.decision;
      right += w1.decision == model.task_index(all[i].task);
      max_deta = std::max({max_deta, (ws.probability - w1.probability).cwiseAbs().maxCoeff(),
                           (wf.probability - w1.probability).cwiseAbs().maxCoeff()});
    }
  }
  std::printf("Maeda split (%d test streams x {whole, first 30 %%}): same decision at 0.5x, 1x, 2x "
              "speed in %d / %d; right at 1x %d; max |delta eta| %.2e\n",
              tested / 2, same, tested, right, max_deta);
  EXPECT_EQ(same, tested);
  EXPECT_LT(max_deta, 0.02);
}

// --------------------------------------------------------------------------- letters as tasks --

TEST(RecogniseLetters, UnseenLettersComeOutUnknownMoreOftenThanSeenOnes) {
  const std::string dir = shared("uci_chartraj/dtwclust_5_per_letter");
  if (dir.empty()) GTEST_SKIP() << "../shared/data/uci_chartraj/dtwclust_5_per_letter not found";
  CsvSchema s;
  s.position_columns = {"x", "y"};
  s.time_column = "t_s";
  std::map<std::string, std::vector<Demonstration>> letters;
  for (const auto& [file, letter] : read_index(dir + "/index.csv", 1))
    letters[letter].push_back(tandem::io::load_demonstration_csv(dir + "/" + file, s));
  const std::string seen = "abcde";
  RecognizerOptions opt;
  opt.features.length = 0.9;        // most of a letter (letters are short, 0.4–0.8 s)
  opt.features.path_quantile = 0.5;
  // The same models under three thresholds (release = threshold − 0.05).
  const double thresholds[] = {0.6, 0.7, 0.8};
  auto rule = [](double th) {
    DecisionRule r;
    r.threshold = th;
    r.release = th - 0.05;
    return r;
  };
  int seen_total = 0, seen_right[3] = {0, 0, 0}, seen_unknown[3] = {0, 0, 0};
  // Seen letters: leave one sample out, train on the other 24.
  for (char held : seen)
    for (int r = 0; r < 5; ++r) {
      std::vector<TaskData> tasks;
      for (char c : seen) {
        TaskData t{std::string(1, c), {}};
        for (int q = 0; q < 5; ++q)
          if (!(c == held && q == r)) t.demos.push_back(letters[t.name][static_cast<size_t>(q)]);
        tasks.push_back(t);
      }
      const TaskRecognizer m = train_task_recognizer(tasks, opt);
      ++seen_total;
      for (int k = 0; k < 3; ++k) {
        const int d = recognise_stream(m.with_rule(rule(thresholds[k])),
                                       letters[std::string(1, held)][static_cast<size_t>(r)].position)
                          .decision;
        seen_right[k] += d == m.task_index(std::string(1, held));
        seen_unknown[k] += d == kUnknownTask;
      }
    }
  // Unseen letters: train on all 25 samples of the seen letters.
  std::vector<TaskData> tasks;
  for (char c : seen) tasks.push_back({std::string(1, c), letters[std::string(1, c)]});
  const TaskRecognizer m = train_task_recognizer(tasks, opt);
  int unseen_total = 0, unseen_unknown[3] = {0, 0, 0};
  for (const auto& [letter, demos] : letters) {
    if (seen.find(letter) != std::string::npos) continue;
    for (const auto& d : demos) {
      ++unseen_total;
      for (int k = 0; k < 3; ++k)
        unseen_unknown[k] += recognise_stream(m.with_rule(rule(thresholds[k])), d.position).decision == kUnknownTask;
    }
  }
  std::printf("UCI letters, tasks {a,b,c,d,e} (window 0.9 of the median duration, path quantile 0.5):\n");
  for (int k = 0; k < 3; ++k)
    std::printf("  threshold %.1f: seen (leave-one-out) %2d / %d right, %2d unknown; unseen letters "
                "unknown %2d / %d (%.0f %%)\n",
                thresholds[k], seen_right[k], seen_total, seen_unknown[k], unseen_unknown[k],
                unseen_total, 100.0 * unseen_unknown[k] / unseen_total);
  const double seen_rate = static_cast<double>(seen_unknown[0]) / seen_total;
  const double unseen_rate = static_cast<double>(unseen_unknown[0]) / unseen_total;
  EXPECT_GT(unseen_rate, seen_rate + 0.3);  // at the default threshold
  EXPECT_GE(seen_right[0], 22);
  EXPECT_GE(unseen_unknown[2], unseen_unknown[0]);  // a stricter threshold says unknown more often
}

TEST(RecogniseLetters, TwoTaskHandwritingPairsAbCd) {
  const std::string dir = shared("thejose5_letters/two_task_ab_cd");
  if (dir.empty()) GTEST_SKIP() << "../shared/data/thejose5_letters/two_task_ab_cd not found";
  CsvSchema s;
  s.position_columns = {"human_x", "human_y"};
  s.sampling_period = 0.01;  // not documented by the data set
  std::vector<TaskData> tasks{{"a->c", {}}, {"b->d", {}}};
  std::vector<std::pair<int, Demonstration>> test;
  int idx = 0;
  for (const auto& [file, task] : read_index(dir + "/index.csv", 1)) {
    ++idx;  // pairs 1..100
    const int c = task == "1" ? 0 : 1;
    Demonstration d = tandem::io::load_demonstration_csv(dir + "/" + file, s);
    const int in_task = c == 0 ? idx : idx - 50;
    if (in_task <= 40) tasks[static_cast<size_t>(c)].demos.push_back(d);
    else test.emplace_back(c, d);
  }
  ASSERT_EQ(test.size(), 20u);
  const TaskRecognizer m = train_task_recognizer(tasks);
  int right = 0, unknown = 0;
  for (const auto& [c, d] : test) {
    const int n30 = static_cast<int>(std::lround(0.3 * d.samples()));
    const int dec = recognise_stream(m, d.position.topRows(n30)).decision;
    right += dec == c;
    unknown += dec == kUnknownTask;
  }
  std::printf("thejose5 two-task a->c / b->d, first 30 %% of the human letter: %d / 20 right, %d unknown\n",
              right, unknown);
  EXPECT_GE(right, 18);
}

// ---------------------------------------------------------------------------- decision rule --

TEST(RecogniseDecision, ThresholdHysteresisAndUnknown) {
  DecisionRule r;  // threshold 0.6, release 0.55, min_progress 0.3
  using V = Eigen::Vector3d;
  EXPECT_EQ(decide(r, V(0.9, 0.1, 0.1), 0.2, kUnknownTask), kUnknownTask);  // window too empty
  EXPECT_EQ(decide(r, V(0.59, 0.1, 0.1), 0.5, kUnknownTask), kUnknownTask); // nobody passes
  EXPECT_EQ(decide(r, V(0.5, 0.5, 0.5), 1.0, kUnknownTask), kUnknownTask);  // the prior
  EXPECT_EQ(decide(r, V(0.61, 0.1, 0.1), 0.5, kUnknownTask), 0);
  EXPECT_EQ(decide(r, V(0.57, 0.1, 0.1), 0.5, 0), 0);             // kept: above release
  EXPECT_EQ(decide(r, V(0.54, 0.1, 0.1), 0.5, 0), kUnknownTask);  // released
  EXPECT_EQ(decide(r, V(0.57, 0.59, 0.1), 0.5, 0), 0);            // challenger below threshold
  EXPECT_EQ(decide(r, V(0.7, 0.65, 0.1), 0.5, 0), 0);             // challenger not larger
  EXPECT_EQ(decide(r, V(0.62, 0.65, 0.1), 0.5, 0), 1);            // challenger takes over
  EXPECT_EQ(decide(r, V(0.5, 0.62, 0.7), 0.5, 0), 2);             // released, best passes
  DecisionRule bad = r;
  bad.threshold = 0.5;
  EXPECT_FALSE(bad.validate().empty());
  bad = r;
  bad.release = 0.7;
  EXPECT_FALSE(bad.validate().empty());
}

TEST(RecogniseDecision, OnlineProbabilitiesFollowTheStreamAndFarStreamsAreUnknown) {
  const TaskRecognizer& m = synthetic_model();
  const auto tasks = synthetic_tasks(2);  // new draws
  Eigen::MatrixXd per;
  Eigen::VectorXi dec;
  const RecognizerWorkspace ws = recognise_stream(m, tasks[1].demos[2].position, &per, &dec);
  EXPECT_EQ(ws.decision, 1);
  EXPECT_NEAR(ws.distribution.sum(), 1.0, 1e-12);
  EXPECT_GT(per(per.rows() - 1, 1), 0.6);
  EXPECT_EQ(dec(0), kUnknownTask);  // one sample: the window is empty
  // Far from every training stream: the prior, unknown.
  Eigen::MatrixXd far = tasks[0].demos[0].position;
  far.col(0).array() += 50.0;
  const RecognizerWorkspace wf = recognise_stream(m, far);
  EXPECT_EQ(wf.decision, kUnknownTask);
  EXPECT_NEAR(wf.probability.maxCoeff(), 0.5, 1e-6);
}

// ------------------------------------------------------------------------------------- JSON --

TEST(RecogniseJson, RoundTripGivesTheSameProbabilities) {
  const TaskRecognizer& m = synthetic_model();
  const nlohmann::json j = m;
  const std::string text = j.dump();
  const TaskRecognizer back = nlohmann::json::parse(text).get<TaskRecognizer>();
  EXPECT_EQ(back.task_names(), m.task_names());
  EXPECT_EQ(back.window().path_length, m.window().path_length);
  const auto tasks = synthetic_tasks(3);
  for (const auto& t : tasks) {
    const RecognizerWorkspace a = recognise_stream(m, t.demos[0].position);
    const RecognizerWorkspace b = recognise_stream(back, t.demos[0].position);
    EXPECT_LT((a.probability - b.probability).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_EQ(a.decision, b.decision);
  }
  std::printf("recognizer JSON: %zu bytes for %d tasks, %d training streams, %d features\n",
              text.size(), m.tasks(), m.classifier(0).n(), m.window().dim());
}

TEST(RecogniseJson, LoadingRejectsBadContentWithOneClearReason) {
  const nlohmann::json good = synthetic_model();
  auto expect_error = [&](nlohmann::json j, const std::string& needle) {
    try {
      recognizer_from_json(j);
      ADD_FAILURE() << "no error for " << needle;
    } catch (const tandem::Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  nlohmann::json j = good;
  j["tasks"] = nlohmann::json::array();
  expect_error(j, "recognizer: tasks: the model has no tasks");
  j = good;
  j["training"]["features"][3][2] = std::nan("");
  expect_error(j, "recognizer: training.features[3][2]: must be finite");
  j = good;
  j["classifiers"][1]["mode"][0] = j["classifiers"][1]["mode"][0].get<double>() + 0.1;
  expect_error(j, "recognizer: classifiers[1].mode: disagrees");
  j = good;
  j["classifiers"][0]["log_ell"].erase(0);
  expect_error(j, "recognizer: classifiers[0].log_ell: has ");
  j = good;
  j["features"]["points"] = 3;
  expect_error(j, "entries, expected");
  j = good;
  j.erase("decision");
  expect_error(j, "recognizer: decision: required field missing");
  j = good;
  j["decision"]["threshold"] = 0.4;
  expect_error(j, "threshold");
  j = good;
  j["version"] = 2;
  expect_error(j, "unsupported version");
  j = good;
  j["training"]["task"][0] = 5;
  expect_error(j, "recognizer: training.task[0]: must be in [0, 1], got 5");
  j = good;
  j["tasks"][1] = j["tasks"][0];
  expect_error(j, "recognizer: classifiers[1].task: must be \"x\"");  // classifier/task order check fires first
  expect_error(nlohmann::json::array(), "recognizer: (top level): expected an object, got array");
  j = good;
  j["colour"] = "red";
  expect_error(j, "recognizer: colour: unknown field");
  j = good;
  j["features"]["points"] = 4294967299.0;  // a float is not an integer
  expect_error(j, "recognizer: features.points: expected an integer, got number");
  j = good;
  j["features"]["points"] = 18446744073709551615ULL;  // never wrapped to -1
  expect_error(j, "recognizer: features.points: must be in");
  j = good;
  j["probability_approx"] = "exact";
  expect_error(j, "recognizer: probability_approx: must be \"mackay\" or \"probit\", got \"exact\"");
}

// ------------------------------------------------------------------------------- bad inputs --

TEST(RecogniseBadInputs, ClearErrorAndNoStateChange) {
  const TaskRecognizer& m = synthetic_model();
  // A model without tasks.
  EXPECT_THROW(TaskRecognizer({}, m.window(), {}, Eigen::VectorXi(), DecisionRule{},
                              ProbabilityApprox::mackay),
               tandem::Error);
  EXPECT_THROW(train_task_recognizer({}), tandem::Error);
  auto one = synthetic_tasks(1);
  one.pop_back();
  EXPECT_THROW(train_task_recognizer(one), tandem::Error);  // one-vs-rest needs two
  // Window too short at training.
  RecognizerOptions o;
  o.features.unit = WindowUnit::seconds;
  o.features.length = 0.001;
  try {
    train_task_recognizer(synthetic_tasks(1), o);
    ADD_FAILURE() << "no error";
  } catch (const tandem::Error& e) {
    EXPECT_NE(std::string(e.what()).find("too short"), std::string::npos) << e.what();
  }
  // Online: a NaN sample or a wrong-sized one changes nothing.
  RecognizerWorkspace ws(m);
  const Eigen::MatrixXd P = synthetic_tasks(4)[0].demos[1].position;
  for (int k = 0; k < 30; ++k) observe(m, ws, P.row(k).transpose());
  const Eigen::VectorXd f0 = ws.tracker.features(), p0 = ws.probability, d0 = ws.distribution;
  const int dec0 = ws.decision, up0 = ws.updates, n0 = ws.tracker.samples();
  const ObserveResult r = observe(m, ws, Eigen::Vector2d(NAN, 0.3));
  EXPECT_EQ(r.code, ObserveCode::non_finite_observation);
  EXPECT_EQ(r.decision, dec0);
  EXPECT_THROW(observe(m, ws, Eigen::Vector3d(0.1, 0.2, 0.3)), tandem::Error);
  EXPECT_EQ(ws.tracker.features(), f0);
  EXPECT_EQ(ws.probability, p0);
  EXPECT_EQ(ws.distribution, d0);
  EXPECT_EQ(ws.decision, dec0);
  EXPECT_EQ(ws.updates, up0);
  EXPECT_EQ(ws.tracker.samples(), n0);
  // Batch: too short, NaN, wrong channels.
  try {
    recognise_stream(m, P.topRows(1));
    ADD_FAILURE() << "no error";
  } catch (const tandem::Error& e) {
    EXPECT_NE(std::string(e.what()).find("too short"), std::string::npos) << e.what();
  }
  Eigen::MatrixXd Pn = P;
  Pn(7, 0) = NAN;
  EXPECT_THROW(recognise_stream(m, Pn), tandem::Error);
  EXPECT_THROW(recognise_stream(m, Eigen::MatrixXd::Zero(10, 3)), tandem::Error);
  // A workspace of another model is refused.
  std::vector<TaskData> three = synthetic_tasks(1);
  three.push_back({"z", three[0].demos});
  for (auto& d : three[2].demos) d.position.col(0).array() += 2.0;
  const TaskRecognizer m3 = train_task_recognizer(three);
  RecognizerWorkspace w3(m3);
  EXPECT_THROW(observe(m, w3, P.row(0).transpose()), tandem::Error);
}

// Training on partly filled windows (RecognizerOptions::prefix_fills): each extra row is the
// features of a stream's beginning, cut at the first sample whose window fill reaches the level
// (stream_features of that prefix, another path than the training's FeatureTracker), with the
// stream's task; the whole streams come first, unchanged.
TEST(RecogniseTraining, PrefixFillsAddTheBeginningsOfTheStreams) {
  const auto tasks = synthetic_tasks(8);
  RecognizerOptions o;
  o.prefix_fills = {0.25, 0.5};
  const TaskRecognizer m = train_task_recognizer(tasks, o);
  const TaskRecognizer plain = train_task_recognizer(tasks);
  const int S = 12;  // streams
  const Eigen::MatrixXd& X = m.training_features();
  ASSERT_EQ(X.rows(), 3 * S);
  EXPECT_EQ((X.topRows(S) - plain.training_features()).cwiseAbs().maxCoeff(), 0.0);
  const FeatureWindow& w = m.window();
  int row = S;
  for (double p : o.prefix_fills)
    for (int c = 0; c < 2; ++c)
      for (const auto& d : tasks[static_cast<size_t>(c)].demos) {
        Eigen::Index k = 2;
        double fill = 0.0;
        Eigen::VectorXd f;
        for (; k <= d.position.rows(); ++k) {
          f = stream_features(w, d.position.topRows(k), &fill);
          if (fill >= p) break;
        }
        ASSERT_GE(fill, p);
        EXPECT_LT((X.row(row).transpose() - f).cwiseAbs().maxCoeff(), 1e-12) << "row " << row;
        EXPECT_EQ(m.training_tasks()(row), c);
        ++row;
      }
  o.prefix_fills = {1.0};
  EXPECT_THROW(train_task_recognizer(tasks, o), tandem::Error);
}

// The point fills (RecognizerOptions::point_fills): the fills where the window reaches each
// inner feature point, j / (M − 1), merged with the listed ones (each once, ascending); each
// stream's row at fill j / (M − 1) has its first j + 1 points where the stream first crossed
// them (those of the complete window) and the later ones at the sample that reached point j.
TEST(RecogniseTraining, PointFillsAreTheWindowsFeaturePoints) {
  RecognizerOptions o;
  EXPECT_TRUE(training_fills(o).empty());
  o.features.points = 5;
  o.point_fills = true;
  EXPECT_EQ(training_fills(o), (std::vector<double>{0.25, 0.5, 0.75}));
  o.prefix_fills = {0.5, 0.1};
  EXPECT_EQ(training_fills(o), (std::vector<double>{0.1, 0.25, 0.5, 0.75}));
  o.prefix_fills.clear();
  const auto tasks = synthetic_tasks(8);
  const TaskRecognizer m = train_task_recognizer(tasks, o);
  const int S = 12, M = 5;
  const Eigen::MatrixXd& X = m.training_features();
  ASSERT_EQ(X.rows(), S * (M - 1));
  const int F = m.window().channels;
  for (int j = 1; j + 1 < M; ++j)
    for (int i = 0; i < S; ++i) {
      const Eigen::Index r = static_cast<Eigen::Index>(j) * S + i;
      // Points 0 … j: those of the complete window (the same crossings).
      EXPECT_LT((X.row(r).head((j + 1) * F) - X.row(i).head((j + 1) * F)).cwiseAbs().maxCoeff(), 1e-12)
          << "fill " << j << "/" << M - 1 << ", stream " << i;
      // Points j + 1 … M − 1 hold one sample, the latest at that fill.
      for (int q = j + 1; q < M; ++q)
        EXPECT_EQ((X.row(r).segment(q * F, F) - X.row(r).segment((j + 1) * F, F)).cwiseAbs().maxCoeff(), 0.0);
    }
}

// The partial-window classifiers (RecognizerOptions::partial_classifiers): trained on the
// streams' beginnings at the window's feature points only — the rows a point-fills recognizer
// adds, in the same order — with hyper-parameters of their own; the complete windows'
// classifiers are exactly those without the option. Online, every η while the window fills is
// the partial classifiers' probability of the features so far, written out with a fresh
// workspace, and every η after it is the complete windows'. The file keeps them.
TEST(RecogniseTraining, PartialClassifiersServeThePartlyFilledWindows) {
  RecognizerOptions o;
  o.features.points = 5;
  o.later_offset = 0.0;  // η is the first window's throughout
  const auto tasks = synthetic_tasks(8);
  const TaskRecognizer plain = train_task_recognizer(tasks, o);
  EXPECT_TRUE(plain.partial_classifiers().empty());
  RecognizerOptions op = o;
  op.partial_classifiers = true;
  const TaskRecognizer m = train_task_recognizer(tasks, op);
  RecognizerOptions of = o;
  of.point_fills = true;
  const TaskRecognizer filled = train_task_recognizer(tasks, of);
  const int S = 12, M = 5;
  ASSERT_EQ(m.partial_classifiers().size(), 2u);
  const Eigen::MatrixXd& Xp = m.partial_classifiers().front().inputs();
  ASSERT_EQ(Xp.rows(), S * (M - 2));
  EXPECT_EQ(Xp, filled.training_features().bottomRows(S * (M - 2)));
  EXPECT_EQ(m.partial_training_tasks(), filled.training_tasks().tail(S * (M - 2)));
  EXPECT_EQ(m.training_features(), plain.training_features());
  for (int c = 0; c < 2; ++c) {
    EXPECT_EQ(m.classifier(c).hyper().log_ell, plain.classifier(c).hyper().log_ell);
    EXPECT_EQ(m.classifier(c).mode().phi, plain.classifier(c).mode().phi);
  }
  EXPECT_EQ(m.max_training_rows(), S * (M - 2));

  const nlohmann::json j = m;
  const TaskRecognizer back = recognizer_from_json(nlohmann::json::parse(j.dump()));
  ASSERT_EQ(back.partial_classifiers().size(), 2u);
  int partial_steps = 0, complete_steps = 0;
  double largest_change = 0.0;  // how far the partial classifiers move η from the plain ones'
  for (const auto& t : synthetic_tasks(9))
    for (const auto& d : t.demos) {
      RecognizerWorkspace ws(m), wb(back), wp(plain);
      for (Eigen::Index k = 0; k < d.position.rows(); ++k) {
        const bool was_complete = ws.tracker.complete();
        const ObserveResult r = observe(m, ws, d.position.row(k).transpose());
        observe(back, wb, d.position.row(k).transpose());
        observe(plain, wp, d.position.row(k).transpose());
        ASSERT_LT((ws.probability - wb.probability).cwiseAbs().maxCoeff(), 1e-12) << "file round trip, step " << k;
        if (was_complete) continue;  // η stays once the window is full
        const bool partial = r.progress < 1.0;
        (partial ? partial_steps : complete_steps) += 1;
        GpcWorkspace g(S * (M - 2));
        for (int c = 0; c < 2; ++c) {
          const LaplaceGpc& gpc = partial ? m.partial_classifiers()[static_cast<size_t>(c)] : m.classifier(c);
          ASSERT_NEAR(ws.probability(c), gpc.probability(ws.tracker.features(), g, m.approx()), 1e-14) << "step " << k;
        }
        if (partial) largest_change = std::max(largest_change, (ws.probability - wp.probability).cwiseAbs().maxCoeff());
        else
          EXPECT_EQ(ws.probability, wp.probability);  // the complete windows: as without the option
      }
    }
  std::printf("partial classifiers: %d partly filled and %d complete steps, eta moved by up to %.3f\n", partial_steps,
              complete_steps, largest_change);
  EXPECT_GT(partial_steps, 0);
  EXPECT_GT(complete_steps, 0);
  EXPECT_GT(largest_change, 0.05);

  // A partial set whose labels disagree with its training tasks is refused.
  Eigen::VectorXi wrong = m.partial_training_tasks();
  wrong(0) = 1 - wrong(0);
  EXPECT_THROW(m.with_partial_classifiers(m.partial_classifiers(), wrong), tandem::Error);
  nlohmann::json bad = j;
  bad["partial"]["classifiers"].erase(1);
  EXPECT_THROW(recognizer_from_json(bad), tandem::Error);
}
