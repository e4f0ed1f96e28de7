#include "tandem/eval/evaluation.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <sstream>

#include "tandem/core/error.hpp"
#include "tandem/eval/command_smoother.hpp"
#include "tandem/eval/filter_bank_predictor.hpp"
#include "tandem/eval/filter_predictor.hpp"
#include "tandem/eval/online_harness.hpp"
#include "tandem/eval/promp.hpp"
#include "tandem/eval/promp_predictor.hpp"
#include "tandem/io/demonstration.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "tandem/model/training.hpp"
#include "tandem/recognise/task_recognizer.hpp"

namespace tandem::eval {

model::TrainOptions evaluation_train_options(int max_points, int stride) {
  model::TrainOptions o;
  o.max_points = max_points;
  o.budget_us = 1e6;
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

namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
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

// Pools the metrics of several runs (folds): step-weighted means, maxima of the maxima.
struct Pool {
  double se = 0, cov = 0, nll = 0, jerk = 0, tjerk = 0, secs = 0;
  OnlineMetrics m;
  void add(const OnlineMetrics& r, int Q) {
    se += r.rmse * r.rmse * r.steps * Q;
    cov += r.coverage * r.steps;
    nll += r.nll * r.steps;
    jerk += r.mean_sq_jerk * r.steps;
    tjerk += r.truth_mean_sq_jerk * r.steps;
    secs += r.step_seconds_mean * r.steps;
    m.max_jump = std::max(m.max_jump, r.max_jump);
    m.truth_max_jump = std::max(m.truth_max_jump, r.truth_max_jump);
    m.step_seconds_max = std::max(m.step_seconds_max, r.step_seconds_max);
    m.steps += r.steps;
    m.episodes += r.episodes;
    q = Q;
  }
  OnlineMetrics result() const {
    OnlineMetrics o = m;
    const double n = std::max(1, m.steps);
    o.rmse = std::sqrt(se / (n * std::max(q, 1)));
    o.coverage = cov / n;
    o.nll = nll / n;
    o.mean_sq_jerk = jerk / n;
    o.truth_mean_sq_jerk = tjerk / n;
    o.step_seconds_mean = secs / n;
    return o;
  }
  int q = 0;
};

struct Out {
  json rows = json::array();
  json recognition = json::array();
  json observed_fraction = json::array();  // Maeda: human seen over the first part only
  json figures = json::object();
  json timing = json::object();
  std::function<void(const std::string&)> log;
  void say(const std::string& s) const {
    if (log) log(s);
  }
  void row(const std::string& part, const std::string& condition, const std::string& method,
           const OnlineMetrics& m, json extra = json::object()) {
    json r{{"part", part}, {"condition", condition}, {"method", method}, {"metrics", metrics_json(m)}};
    for (auto it = extra.begin(); it != extra.end(); ++it) r[it.key()] = it.value();
    rows.push_back(r);
    char b[256];
    std::snprintf(b, sizeof b, "%-9s %-22s %-34s RMSE %.4f  jump %.4f (truth %.4f)  coverage %.3f  NLL %7.3f  %.0f us",
                  part.c_str(), condition.c_str(), method.c_str(), m.rmse, m.max_jump, m.truth_max_jump,
                  m.coverage, m.nll, 1e6 * m.step_seconds_mean);
    say(b);
  }
};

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

std::string cond_stride(int s) { return s == 1 ? "every sample" : "every " + std::to_string(s) + "th"; }

// ------------------------------------------------------------------ paired 2-D letters --

struct PairedSet {
  std::string part;
  std::vector<Episode> train, test;
  std::vector<std::string> hnames, rnames;
};

void run_paired(const PairedSet& set, const EvaluationOptions& o, bool with_warp, bool with_degraded, Out& out) {
  std::vector<io::Demonstration> H, R;
  episodes_to_demonstrations(set.train, set.hnames, set.rnames, H, R);
  auto t0 = Clock::now();
  auto promp = std::make_shared<const eval::Promp>(eval::Promp::fit(H, R));
  const double promp_s = seconds_since(t0);
  t0 = Clock::now();
  const model::TrainOptions train_options = evaluation_train_options(o.letters_points, o.letters_filter_stride);
  const model::TaskModel tm = model::train_task(set.part, H, R, 1.0, train_options);
  const double train_s = seconds_since(t0);
  // The speed-range option (TrainOptions::rate_range_lo/hi = 0.5, 2): a second tandem model,
  // same settings otherwise, in every row of this part beside the default one.
  model::TrainOptions wide_rate = evaluation_train_options(o.letters_points, o.letters_filter_stride);
  wide_rate.rate_range_lo = 0.5;
  wide_rate.rate_range_hi = 2.0;
  t0 = Clock::now();
  const model::TaskModel tm_wide = model::train_task(set.part, H, R, 1.0, wide_rate);
  const double train_wide_s = seconds_since(t0);
  out.timing[set.part + "_train_s"] = {{"tandem", train_s}, {"tandem_rate_range", train_wide_s}, {"iProMP", promp_s}};
  {
    char b[320];
    std::snprintf(b, sizeof b,
                  "%s: trained tandem (D = %d, N_f = %d, N_h = %d; h noise x%.3f, calibration NIS %.3f -> %.3f) in %.1f s, "
                  "iProMP in %.3f s",
                  set.part.c_str(), tm.filter->state_dim(), tm.filter->f().n(), tm.filter->h().n(), tm.noise_inflation,
                  tm.calibration_nis_before, tm.calibration_nis_after, train_s, promp_s);
    out.say(b);
  }
  const int Q = static_cast<int>(set.rnames.size());
  // The state train_task built: [q | s | ρ | z] with these options (the rate after the phase).
  const model::StateLayout layout = train_options.layout(Q, static_cast<int>(H.size()));
  require(layout.dim() == tm.filter->state_dim() && layout.rate_index() >= 0,
          "evaluation: the letters model's state is not the trained layout");
  const int i_rate = layout.rate_index();
  FilterPredictor fp(tm, o.letters_filter_stride, Q);
  FilterPredictor fr(tm_wide, o.letters_filter_stride, Q);
  // With the progressive update (filter::ProgressiveUpdate, at most 4 sub-updates, ratio 4):
  // the wide rate prior makes the early beliefs wide, where it pays (docs/evaluation.md).
  fr.set_progressive(filter::ProgressiveUpdate{4, 4.0});
  fr.set_name("tandem GP-ADF, speed range 0.5-2 + progressive (option)");
  // The speed-bank option (FilterBankPredictor): five copies of the default filter with the
  // initial rate at 0.5, 0.71, 1, 1.41, 2 x (log-spaced over the warps' range), equal prior.
  FilterBankPredictor fb(tm, o.letters_filter_stride, Q, i_rate, {0.5, std::sqrt(0.5), 1.0, std::sqrt(2.0), 2.0},
                         {1.0, 1.0, 1.0, 1.0, 1.0});
  // The step-limiter option (FilterPredictor::set_step_limit), reported beside the raw filter:
  // the training demonstrations' largest recorded step per filter step at the mean rate.
  FilterPredictor fl(tm, o.letters_filter_stride, Q);
  {
    const double rbar = tm.initial_mean(i_rate), dt = o.letters_filter_stride;
    double lim = 0.0;
    for (const Episode& e : set.train) {
      const double rho = 1.0 / std::max(1.0, std::round(e.duration() / dt));
      for (int k = 1; k < e.samples(); ++k) {
        const double steps = std::max(1e-9, (e.time(k) - e.time(k - 1)) / dt);
        lim = std::max(lim, (e.robot.row(k) - e.robot.row(k - 1)).norm() / steps * rbar / rho);
      }
    }
    fl.set_step_limit(lim, i_rate, rbar);
    out.timing[set.part + "_step_limit"] = lim;
    char b[160];
    std::snprintf(b, sizeof b, "%s: step-limiter option: %.4f per step at the mean rate (training demonstrations)",
                  set.part.c_str(), lim);
    out.say(b);
  }
  PrompPredictor pe(promp, {}, false), pk(promp, {}, true);
  // The command-smoother option (CommandSmoother) over both methods alike: each correction an
  // observation makes reaches the command over the next steps, half of it at once.
  CommandSmoother fs(fp, Q, o.smoother_decay), ps(pe, Q, o.smoother_decay);
  eval::PrompOnlineOptions wide;
  wide.grid = 61;
  wide.min_scaling = 0.4;
  wide.max_scaling = 2.5;
  PrompPredictor pw(promp, wide, false);
  const std::string wide_name = "iProMP (phase estimated, grid 0.4-2.5)";

  for (int s : o.strides) {
    OnlineProtocol p;
    p.stride = s;
    std::vector<std::pair<std::string, EpisodeTrace>> traces;
    for (OnlinePredictor* m : std::initializer_list<OnlinePredictor*>{&fp, &fr, &fb, &fl, &fs, &pe, &ps, &pk}) {
      std::vector<EpisodeTrace> tr;
      out.row(set.part, cond_stride(s), m->name(), run_online(*m, set.test, p, &tr), {{"stride", s}});
      if (m != &fs && m != &ps) traces.emplace_back(m->name(), tr.front());  // figures: the methods
    }
    out.figures[set.part + "_stride" + std::to_string(s)] = trace_json(set.test.front(), traces, s);
  }
  if (with_warp) {
    for (double v : o.speeds) {
      std::vector<Episode> w;
      for (const Episode& e : set.test) w.push_back(warp_episode(e, v));
      OnlineProtocol p;
      p.stride = o.warp_stride;
      char c[64];
      std::snprintf(c, sizeof c, "%.2fx, every %dth", v, o.warp_stride);
      std::vector<std::pair<std::string, EpisodeTrace>> traces;
      for (OnlinePredictor* m : std::initializer_list<OnlinePredictor*>{&fp, &fr, &fb, &fl, &fs, &pe, &ps, &pw, &pk}) {
        std::vector<EpisodeTrace> tr;
        const std::string name = m == &pw ? wide_name : m->name();
        out.row("warp", c, name, run_online(*m, w, p, &tr), {{"speed", v}, {"stride", o.warp_stride}});
        if (m != &fs && m != &ps) traces.emplace_back(name, tr.front());
      }
      if (v == 2.0 || v == 0.5) {
        char key[32];
        std::snprintf(key, sizeof key, "warp_%.1fx", v);
        out.figures[key] = trace_json(w.front(), traces, o.warp_stride);
      }
    }
  }
  if (with_degraded) {
    const Eigen::VectorXd sigma_h = promp->noise_var().head(promp->human_dof()).cwiseSqrt();
    out.timing["sigma_h"] = std::vector<double>(sigma_h.data(), sigma_h.data() + sigma_h.size());
    std::vector<std::pair<std::string, OnlineProtocol>> conds;
    {
      OnlineProtocol p;
      p.drop_fraction = o.drop_fraction;
      p.seed = o.seed;
      char c[64];
      std::snprintf(c, sizeof c, "%.0f %% dropped", 100 * o.drop_fraction);
      conds.emplace_back(c, p);
    }
    for (double k : o.noise_levels) {
      OnlineProtocol p;
      p.noise_sd = k * sigma_h;
      p.seed = o.seed;
      char c[64];
      std::snprintf(c, sizeof c, "noise %gx sigma_H", k);
      conds.emplace_back(c, p);
    }
    for (const auto& [c, p] : conds)
      for (OnlinePredictor* m : std::initializer_list<OnlinePredictor*>{&fp, &fr, &pe})
        out.row("degraded", c, m->name(), run_online(*m, set.test, p),
                {{"drop_fraction", p.drop_fraction},
                 {"noise_sd", std::vector<double>(p.noise_sd.data(), p.noise_sd.data() + p.noise_sd.size())}});
  }
}

// ------------------------------------------------------------------------------- Maeda --

// Forwards the human samples only up to a cutoff time: the method predicts the rest.
class ObserveUntil : public OnlinePredictor {
 public:
  ObserveUntil(OnlinePredictor& m, double cutoff) : m_(m), cut_(cutoff) {}
  std::string name() const override { return m_.name(); }
  void reset(double duration) override { m_.reset(duration); }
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
  auto t0 = Clock::now();
  // Trajectories: leave one out within its task.
  Pool pool_f, pool_p;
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
        model::train_task("task", h, r, dt, evaluation_train_options(o.maeda_points, o.maeda_filter_stride));
    auto promp = std::make_shared<const eval::Promp>(eval::Promp::fit(h, r));
    FilterPredictor fp(tm, period, 7);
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
    const recognise::TaskRecognizer rec = recognise::train_task_recognizer(tasks);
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
  if (letters_train < 2 || letters_test < 1 || letters_train + letters_test > 50)
    return "letters: need ≥ 2 training and ≥ 1 test pairs, at most 50 in all";
  for (int s : strides)
    if (s < 1) return "strides must be ≥ 1";
  for (double v : speeds)
    if (!(std::isfinite(v) && v > 0)) return "speeds must be positive";
  if (warp_stride < 1) return "warp stride must be ≥ 1";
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
  if (o.letters || o.warp || o.degraded) {
    const std::string dir = o.shared_data_dir + "/thejose5_letters/a_b_pairs";
    require(std::filesystem::is_directory(dir), "evaluate: letters folder not found: " + dir);
    PairedSet set;
    set.part = "letters";
    set.hnames = {"b_x", "b_y"};
    set.rnames = {"a_x", "a_y"};
    set.train = load_episodes(letter_pair_files(dir, 1, o.letters_train), set.hnames, set.rnames);
    set.test = load_episodes(letter_pair_files(dir, o.letters_train + 1, o.letters_train + o.letters_test), set.hnames,
                             set.rnames);
    EvaluationOptions lo = o;
    if (!o.letters) lo.strides.clear();  // letters rows only when asked
    const auto t1 = Clock::now();
    run_paired(set, lo, o.warp, o.degraded, out);
    out.timing["letters_warp_degraded_s"] = seconds_since(t1);
  }
  if (o.maeda) {
    const std::string dir = o.shared_data_dir + "/maeda_handover_3task";
    require(std::filesystem::is_directory(dir), "evaluate: Maeda folder not found: " + dir);
    run_maeda(dir, o, out);
  }
  if (o.uci) {
    const auto t1 = Clock::now();
    const std::vector<Episode> all = load_uci_a(o.data_dir + "/uci_chartraj/mrfdepth_a_first50.csv");
    require(all.size() >= 50, "evaluate: the UCI file has fewer than 50 letters");
    PairedSet set;
    set.part = "uci";
    set.hnames = {"x"};
    set.rnames = {"y"};
    set.train.assign(all.begin(), all.begin() + o.letters_train);
    set.test.assign(all.begin() + o.letters_train, all.begin() + o.letters_train + o.letters_test);
    run_paired(set, o, false, false, out);
    out.timing["uci_s"] = seconds_since(t1);
  }
  out.timing["total_s"] = seconds_since(t0);
  json settings{{"letters_train", o.letters_train}, {"letters_test", o.letters_test}, {"strides", o.strides},
                {"speeds", o.speeds}, {"warp_stride", o.warp_stride}, {"drop_fraction", o.drop_fraction},
                {"noise_levels", o.noise_levels}, {"maeda_folds", o.maeda_folds}, {"fractions", o.fractions},
                {"letters_points", o.letters_points}, {"maeda_points", o.maeda_points},
                {"letters_filter_stride", o.letters_filter_stride}, {"maeda_filter_stride", o.maeda_filter_stride},
                {"seed", o.seed}, {"band", "95 % (1.96 sd)"},
                {"noise_definition", "sigma_H: the iProMP fit's pooled ridge residual per human DoF"}};
  return json{{"tool", "tandem evaluate"}, {"settings", settings}, {"rows", out.rows},
              {"recognition", out.recognition}, {"maeda_observed_fraction", out.observed_fraction}, {"figures", out.figures}, {"timing", out.timing}};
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
