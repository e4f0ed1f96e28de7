// `tandem evaluate`, the Maeda 3-task hand-overs: tandem's filter and the iProMP baseline on
// the joint trajectories (leave one out within a task, the human seen whole or over a first
// part only), and tandem's task recognizer against iProMP's likelihoods.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "evaluation_internal.hpp"
#include "tandem/core/error.hpp"
#include "tandem/eval/filter_predictor.hpp"
#include "tandem/eval/online_harness.hpp"
#include "tandem/eval/promp.hpp"
#include "tandem/eval/promp_predictor.hpp"
#include "tandem/io/demonstration.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "tandem/model/training.hpp"
#include "tandem/recognise/task_recognizer.hpp"

namespace tandem::eval::detail {

namespace {

// Forwards the human samples only up to a cutoff time: the method predicts the rest.
class ObserveUntil : public OnlinePredictor {
 public:
  ObserveUntil(OnlinePredictor& m, double cutoff) : m_(m), cut_(cutoff) {}
  std::string name() const override { return m_.name(); }
  void reset(double duration) override { m_.reset(duration); }
  void reset_episode(const Episode& e) override { m_.reset_episode(e); }
  bool observe(double t, const Eigen::Ref<const Eigen::VectorXd>& human,
               const Eigen::Ref<const Eigen::VectorXd>& var) override {
    return t <= cut_ ? m_.observe(t, human, var) : false;
  }
  void command(double t, Eigen::Ref<Eigen::VectorXd> mean, Eigen::Ref<Eigen::VectorXd> sd) override {
    m_.command(t, mean, sd);
  }

 private:
  OnlinePredictor& m_;
  double cut_;
};

}  // namespace

void run_maeda(const std::string& dir, const EvaluationOptions& o, Out& out) {
  // index.csv: file,task,n_samples
  std::ifstream in(dir + "/index.csv");
  require(in.good(), "evaluate: cannot read " + dir + "/index.csv");
  std::string line;
  std::getline(in, line);
  std::vector<std::string> files;
  std::vector<int> task_of;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string f, t;
    if (!std::getline(ss, f, ',') || !std::getline(ss, t, ',')) continue;
    files.push_back(dir + "/" + f);
    task_of.push_back(std::stoi(t) - 1);
  }
  require(!files.empty(), "evaluate: " + dir + "/index.csv lists no demonstrations");
  const int C = *std::max_element(task_of.begin(), task_of.end()) + 1;
  io::CsvSchema hs, rs;
  hs.position_columns = {"human_x", "human_y", "human_z"};
  rs.position_columns = {"q1", "q2", "q3", "q4", "q5", "q6", "q7"};
  const double dt = 0.01;  // not stated by the data set; every quantity here is relative to it
  hs.sampling_period = rs.sampling_period = dt;
  const auto Hall = io::load_demonstrations(files, hs);
  const auto Rall = io::load_demonstrations(files, rs);
  const double period = dt * o.maeda_filter_stride;
  auto episode = [&](size_t i) {
    Episode e;
    e.source = files[i];
    e.human = model::resample(Hall[i], period);
    e.robot = model::resample(Rall[i], period);
    e.time = Eigen::VectorXd::LinSpaced(e.human.rows(), 0.0, period * (e.human.rows() - 1));
    return e;
  };
  if (o.speed) {
    // The speed part: per task a model on two thirds of its demonstrations (every third one
    // left out for the test), the groups pooled.
    const auto t1 = Clock::now();
    SpeedModels models(o);
    for (int c = 0; c < C; ++c) {
      std::vector<io::Demonstration> h, r;
      std::vector<Episode> test;
      int k = 0;
      for (size_t j = 0; j < files.size(); ++j) {
        if (task_of[j] != c || (o.speed_maeda_demos > 0 && k >= o.speed_maeda_demos)) continue;
        if (k++ % 3 == 2) {
          test.push_back(episode(j));
        } else {
          h.push_back(Hall[j]);
          r.push_back(Rall[j]);
        }
      }
      models.add(h, r, dt, evaluation_train_options(o.maeda_points, o.maeda_filter_stride, o.rate_modes_walk), period, std::move(test));
    }
    run_speed("maeda", models.groups(), o, out);
    out.timing["speed_maeda_s"] = seconds_since(t1);
  }
  if (!o.maeda) return;
  auto t0 = Clock::now();
  // Trajectories: leave one out within its task.
  MetricsPool pool_f, pool_p;
  std::vector<double> cut_fractions;
  for (double f : o.fractions)
    if (f < 1.0) cut_fractions.push_back(f);
  // per fraction, per method (tandem, iProMP): squared errors and cells, whole motion and rest
  std::vector<std::array<double, 4>> cut_se(cut_fractions.size(), {0, 0, 0, 0});
  std::vector<std::array<long, 2>> cut_n(cut_fractions.size(), {0, 0});
  std::vector<int> folds_done(static_cast<size_t>(C), 0);
  for (size_t i = 0; i < files.size(); ++i) {
    const int c = task_of[i];
    if (o.maeda_folds > 0 && folds_done[static_cast<size_t>(c)] >= o.maeda_folds) continue;
    ++folds_done[static_cast<size_t>(c)];
    std::vector<io::Demonstration> h, r;
    for (size_t j = 0; j < files.size(); ++j)
      if (j != i && task_of[j] == c) {
        h.push_back(Hall[j]);
        r.push_back(Rall[j]);
      }
    const model::TaskModel tm =
        model::train_task("task", h, r, dt, evaluation_train_options(o.maeda_points, o.maeda_filter_stride, o.rate_modes_walk));
    auto promp = std::make_shared<const eval::Promp>(eval::Promp::fit(h, r));
    FilterPredictor fp(tm, period, 7);
    fp.set_gate_settings(o.gate_false_alarm, o.gate_phase_slip);
    PrompPredictor pe(promp, {}, false);
    const Episode e = episode(i);
    OnlineProtocol p;
    std::vector<EpisodeTrace> tf, tp;
    pool_f.add(run_online(fp, {e}, p, &tf), 7);
    pool_p.add(run_online(pe, {e}, p, &tp), 7);
    if (i == 0) out.figures["maeda_fold0"] = trace_json(e, {{fp.name(), tf[0]}, {pe.name(), tp[0]}}, 1);
    for (size_t fi = 0; fi < cut_fractions.size(); ++fi) {
      const double cut = cut_fractions[fi] * e.duration() + 1e-9 * period;
      ObserveUntil cf(fp, cut), cp(pe, cut);
      std::vector<EpisodeTrace> uf, up;
      run_online(cf, {e}, p, &uf);
      run_online(cp, {e}, p, &up);
      for (int k = 0; k < e.samples(); ++k) {
        const double ef = (uf[0].mean.row(k) - e.robot.row(k)).squaredNorm();
        const double ep = (up[0].mean.row(k) - e.robot.row(k)).squaredNorm();
        cut_se[fi][0] += ef;
        cut_se[fi][2] += ep;
        cut_n[fi][0] += 7;
        if (e.time(k) > cut) {
          cut_se[fi][1] += ef;
          cut_se[fi][3] += ep;
          cut_n[fi][1] += 7;
        }
      }
    }
  }
  for (size_t fi = 0; fi < cut_fractions.size(); ++fi) {
    auto rm = [](double se, long n) { return n ? std::sqrt(se / static_cast<double>(n)) : 0.0; };
    const json j{{"fraction", cut_fractions[fi]},
                 {"tandem", {{"rmse_whole", rm(cut_se[fi][0], cut_n[fi][0])}, {"rmse_rest", rm(cut_se[fi][1], cut_n[fi][1])}}},
                 {"iProMP", {{"rmse_whole", rm(cut_se[fi][2], cut_n[fi][0])}, {"rmse_rest", rm(cut_se[fi][3], cut_n[fi][1])}}}};
    out.observed_fraction.push_back(j);
    char b[200];
    std::snprintf(b, sizeof b, "maeda, human seen over the first %3.0f %% only: joint RMSE whole / rest: tandem %.4f / %.4f, iProMP %.4f / %.4f",
                  100 * cut_fractions[fi], j["tandem"]["rmse_whole"].get<double>(), j["tandem"]["rmse_rest"].get<double>(),
                  j["iProMP"]["rmse_whole"].get<double>(), j["iProMP"]["rmse_rest"].get<double>());
    out.say(b);
  }
  const int folds = static_cast<int>(pool_f.m.episodes);
  out.row("maeda", "LOO, every 0.1 s step", "tandem GP-ADF (phase estimated)",
          pool_f.result(), {{"folds", folds}});
  out.row("maeda", "LOO, every 0.1 s step", "iProMP (phase estimated)", pool_p.result(), {{"folds", folds}});
  out.timing["maeda_trajectories_s"] = seconds_since(t0);

  // Recognition: leave one out over all demonstrations, the first fraction of the motion.
  t0 = Clock::now();
  struct Count {
    int argmax = 0, right = 0, unknown = 0, wrong = 0, n = 0;
  };
  std::vector<Count> tandem_c(o.fractions.size()), promp_c(o.fractions.size());
  std::vector<int> per_task(static_cast<size_t>(C), 0);
  for (size_t i = 0; i < files.size(); ++i) {
    const int truth = task_of[i];
    if (o.maeda_folds > 0 && per_task[static_cast<size_t>(truth)] >= o.maeda_folds) continue;
    ++per_task[static_cast<size_t>(truth)];
    std::vector<recognise::TaskData> tasks(static_cast<size_t>(C));
    std::vector<std::vector<io::Demonstration>> th(static_cast<size_t>(C)), tr(static_cast<size_t>(C));
    for (int c = 0; c < C; ++c) tasks[static_cast<size_t>(c)].name = "task" + std::to_string(c + 1);
    for (size_t j = 0; j < files.size(); ++j) {
      if (j == i) continue;
      const auto c = static_cast<size_t>(task_of[j]);
      tasks[c].demos.push_back(Hall[j]);
      th[c].push_back(Hall[j]);
      tr[c].push_back(Rall[j]);
    }
    recognise::RecognizerOptions ro;
    ro.point_fills = o.recognizer_point_fills;
    ro.partial_classifiers = o.recognizer_partial_classifiers;
    ro.later_offset = o.recognizer_later_window;
    const recognise::TaskRecognizer rec = recognise::train_task_recognizer(tasks, ro);
    std::vector<std::unique_ptr<eval::Promp>> pm;
    std::vector<std::unique_ptr<eval::PrompOnline>> po;
    for (int c = 0; c < C; ++c) {
      pm.push_back(std::make_unique<eval::Promp>(eval::Promp::fit(th[static_cast<size_t>(c)], tr[static_cast<size_t>(c)])));
      po.push_back(std::make_unique<eval::PrompOnline>(*pm.back()));
    }
    const Episode e = episode(i);  // iProMP sees the human on the filter's 0.1 s grid
    const Eigen::VectorXd zero = Eigen::VectorXd::Zero(3);
    int fed = 0;
    for (size_t fi = 0; fi < o.fractions.size(); ++fi) {
      const double f = o.fractions[fi];
      const Eigen::MatrixXd& P = Hall[i].position;
      const int n = std::max(2, static_cast<int>(std::lround(f * P.rows())));
      const recognise::RecognizerWorkspace ws = recognise::recognise_stream(rec, P.topRows(std::min<Eigen::Index>(n, P.rows())));
      Eigen::Index am = 0;
      ws.probability.maxCoeff(&am);
      Count& tc = tandem_c[fi];
      ++tc.n;
      tc.argmax += am == truth;
      if (ws.decision == recognise::kUnknownTask) ++tc.unknown;
      else if (ws.decision == truth) ++tc.right;
      else ++tc.wrong;
      // iProMP: every task's ProMP conditioned on the samples of the first fraction; the task
      // whose best time scaling gives the largest observation likelihood.
      const int ne = std::max(1, static_cast<int>(std::lround(f * (e.samples() - 1))) + 1);
      for (; fed < std::min(ne, e.samples()); ++fed)
        for (auto& q : po) q->observe(e.time(fed), e.human.row(fed).transpose(), zero);
      int best = 0;
      double bl = -std::numeric_limits<double>::infinity();
      for (int c = 0; c < C; ++c) {
        const double l = po[static_cast<size_t>(c)]->log_likelihoods().maxCoeff();
        if (l > bl) bl = l, best = c;
      }
      Count& pc = promp_c[fi];
      ++pc.n;
      pc.argmax += best == truth;
      pc.right += best == truth;
      pc.wrong += best != truth;
    }
  }
  for (size_t fi = 0; fi < o.fractions.size(); ++fi) {
    const Count& t = tandem_c[fi];
    const Count& p = promp_c[fi];
    out.recognition.push_back({{"fraction", o.fractions[fi]},
                               {"demonstrations", t.n},
                               {"tandem", {{"argmax", t.argmax}, {"decided_right", t.right}, {"unknown", t.unknown}, {"decided_wrong", t.wrong}}},
                               {"iProMP", {{"argmax", p.argmax}, {"decided_right", p.right}, {"unknown", 0}, {"decided_wrong", p.wrong}}}});
    char b[200];
    std::snprintf(b, sizeof b, "maeda recognition, first %3.0f %%: tandem argmax %d/%d (decided %d right, %d unknown, %d wrong); iProMP %d/%d",
                  100 * o.fractions[fi], t.argmax, t.n, t.right, t.unknown, t.wrong, p.argmax, p.n);
    out.say(b);
  }
  out.timing["maeda_recognition_s"] = seconds_since(t0);
}

}  // namespace tandem::eval::detail
