// Evaluations on the recorded, unlicensed data sets of ../shared/data (read there, never copied):
//  - Maeda et al. 3-task hand-overs: leave-one-out per task, human wrist xyz -> 7 joints;
//  - paired letters: human 'b' -> robot 'a', pairs 1-40 train, 41-50 test.
// Both print their numbers (docs/model.md quotes them). Cheap settings keep the runtime modest;
// the assertions are sanity bounds on the run (every step succeeds, no divergence, calibrated
// band), not the accuracy targets, which docs/model.md reports against the baselines.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>

#include "tandem/eval/online_harness.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "tandem/model/training.hpp"
#include "test_util.hpp"

namespace model = tandem::model;
using tandem::io::Demonstration;

namespace {

model::TrainOptions eval_options(int max_points, int stride) {
  model::TrainOptions o;
  o.max_points = max_points;
  o.budget_us = 1e6;  // sizes set by max_points here
  o.stride = stride;
  o.gpmp.grid = 50;
  o.gpmp.restarts = 1;
  o.retrieval_points = 60;
  o.gp.restarts = 1;
  return o;
}

// The schema-1 state of docs/model.md "Accuracy diagnosis": joints + phase, f on increments.
model::TrainOptions no_style_options(int max_points, int stride) {
  model::TrainOptions o = eval_options(max_points, stride);
  o.style = 0;
  return o;
}

// The default of `tandem train`: joints + phase + phase rate + style (docs/model.md "Style state").
model::TrainOptions style_options(int max_points, int stride) {
  model::TrainOptions o = eval_options(max_points, stride);
  o.phase_rate = true;
  o.style = model::kStyleAuto;
  return o;
}

// Mean of the training robot trajectories at the same normalised phase (a known-phase prior).
Eigen::MatrixXd prior_mean(const std::vector<Demonstration>& robot, int K) {
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(K, robot[0].n_dof());
  for (const auto& d : robot) {
    Demonstration p = d;
    for (Eigen::Index i = 0; i < p.time.size(); ++i) p.time(i) = d.time(i) / d.duration();
    m += model::resample(p, 1.0 / (K - 1)).topRows(K);
  }
  return m / double(robot.size());
}

}  // namespace

TEST(SharedDataEval, MaedaHandoverLeaveOneOut) {
  const std::string root = tandem::test::shared_data_dir();
  if (root.empty()) GTEST_SKIP() << "../shared/data is absent: Maeda hand-over evaluation skipped";
  const std::string dir = root + "/maeda_handover_3task/";
  const int counts[3] = {14, 19, 12};
  tandem::io::CsvSchema hs, rs;
  hs.position_columns = {"human_x", "human_y", "human_z"};
  rs.position_columns = {"q1", "q2", "q3", "q4", "q5", "q6", "q7"};
  hs.sampling_period = rs.sampling_period = 0.01;  // not stated; any value (time is normalised)
  const int stride = 10;
  for (const bool improved : {false, true}) {
  // The small workload runs the default (style) model only: the schema-1 model's check is no
  // more than "it does not diverge", which its full-size run in Release covers.
  if (tandem::test::kSmallWorkload && !improved) continue;
  const model::TrainOptions o = improved ? style_options(100, stride) : no_style_options(60, stride);
  const char* cfg = improved ? "style state (default)" : "no style";
  double se_f = 0, se_p = 0;
  long n = 0;
  int folds = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int task = 1; task <= 3; ++task) {
    std::vector<std::string> files;
    for (int i = 1; i <= counts[task - 1]; ++i) {
      char b[64];
      std::snprintf(b, sizeof b, "task%d_demo%02d.csv", task, i);
      files.push_back(dir + b);
    }
    const auto H = tandem::io::load_demonstrations(files, hs);
    const auto R = tandem::io::load_demonstrations(files, rs);
    double tf = 0, tp = 0;
    long tn = 0;
    // The sanitizer build's small workload (test_util.hpp): the first fold of each task only.
    const size_t folds_run = tandem::test::kSmallWorkload ? 1 : files.size();
    for (size_t out = 0; out < folds_run; ++out) {
      std::vector<Demonstration> h, r;
      for (size_t i = 0; i < files.size(); ++i)
        if (i != out) {
          h.push_back(H[i]);
          r.push_back(R[i]);
        }
      const model::TaskModel tm = model::train_task("t", h, r, 0.01, o);
      const Eigen::MatrixXd obs = model::resample(H[out], 0.01 * stride);
      const Eigen::MatrixXd gt = model::resample(R[out], 0.01 * stride);
      const Eigen::MatrixXd prior = prior_mean(r, static_cast<int>(gt.rows()));
      const model::FilteredSequence fs = model::filter_sequence(tm, obs, Eigen::MatrixXd::Zero(3, 3));
      for (int s : fs.status) EXPECT_EQ(s, 0);
      for (Eigen::Index k = 0; k < gt.rows(); ++k) {
        tf += (fs.mean.row(k).head(7) - gt.row(k)).squaredNorm();
        tp += (prior.row(k) - gt.row(k)).squaredNorm();
        tn += 7;
      }
      ++folds;
    }
    std::printf("[ Maeda task %d, %zu folds, %s ] joint RMSE: filtered %.4f rad, prior mean %.4f rad\n", task,
                folds_run, cfg, std::sqrt(tf / tn), std::sqrt(tp / tn));
    se_f += tf;
    se_p += tp;
    n += tn;
  }
  const double rf = std::sqrt(se_f / n), rp = std::sqrt(se_p / n);
  std::printf("[ Maeda LOO, %d folds, %s, %.1f s ] joint RMSE: filtered %.4f rad, prior mean %.4f rad "
              "(ProMP reference: 0.1038 -> 0.1030 rad)\n",
              folds, cfg, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), rf, rp);
  EXPECT_TRUE(std::isfinite(rf));
  EXPECT_LT(rf, 5.0 * rp) << "the filter diverged";
  // Issue 4's target: clearly better than the ProMP baseline (0.1030 rad) and the prior mean.
  // The ProMP number is over all 45 folds: the small workload's 3 folds (filtered 0.129 rad,
  // prior mean 0.147 rad) are held to the prior mean of the same folds only.
  if (improved) {
    if (!tandem::test::kSmallWorkload) {
      EXPECT_LT(rf, 0.1030);
    }
    EXPECT_LT(rf, 0.9 * rp);
  }
  }
}

TEST(SharedDataEval, LettersHumanBToRobotA) {
  const std::string root = tandem::test::shared_data_dir();
  if (root.empty()) GTEST_SKIP() << "../shared/data is absent: letters evaluation skipped";
  const std::string dir = root + "/thejose5_letters/a_b_pairs";
  tandem::io::CsvSchema hs, rs;
  hs.position_columns = {"b_x", "b_y"};
  rs.position_columns = {"a_x", "a_y"};
  const double period = 0.01;  // not documented; the filter runs at one sample per step
  hs.sampling_period = rs.sampling_period = period;
  auto load = [&](int from, int to, const tandem::io::CsvSchema& s) {
    return tandem::io::load_demonstrations(tandem::eval::letter_pair_files(dir, from, to), s);
  };
  // The sanitizer build's small workload (test_util.hpp): the same models, 4 of the 10 test pairs.
  const int last_test = tandem::test::kSmallWorkload ? 44 : 50;
  const auto Htr = load(1, 40, hs), Rtr = load(1, 40, rs), Hte = load(41, last_test, hs), Rte = load(41, last_test, rs);
  const int stride = 2;
  for (const bool improved : {false, true}) {
  const char* cfg = improved ? "style state (default)" : "no style";
  const auto t0 = std::chrono::steady_clock::now();
  const model::TaskModel tm = model::train_task(
      "ab", Htr, Rtr, period, improved ? style_options(300, stride) : no_style_options(100, stride));
  const double train_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  double se_f = 0, se_p = 0, jump = 0;
  long n = 0, inside = 0, points = 0, gated = 0;
  for (size_t i = 0; i < Hte.size(); ++i) {
    const Eigen::MatrixXd obs = model::resample(Hte[i], period * stride);
    const Eigen::MatrixXd gt = model::resample(Rte[i], period * stride);
    const Eigen::MatrixXd prior = prior_mean(Rtr, static_cast<int>(gt.rows()));
    const model::FilteredSequence fs = model::filter_sequence(
        tm, obs, Eigen::MatrixXd::Zero(2, 2), tm.gate(period * stride));
    for (int s : fs.status) EXPECT_TRUE(s == 0 || s == static_cast<int>(tandem::filter::StepCode::gated)) << s;
    gated += fs.gated;
    for (Eigen::Index k = 0; k < gt.rows(); ++k) {
      se_f += (fs.mean.row(k).head(2) - gt.row(k)).squaredNorm();
      se_p += (prior.row(k) - gt.row(k)).squaredNorm();
      n += 2;
      for (int c = 0; c < 2; ++c) {
        inside += std::abs(fs.mean(k, c) - gt(k, c)) <= 1.959963984540054 * fs.sd(k, c);
        ++points;
      }
      if (k > 0) jump = std::max(jump, (fs.mean.row(k).head(2) - fs.mean.row(k - 1).head(2)).norm());
    }
  }
  double gt_jump = 0;
  for (const auto& d : Rte) {
    const Eigen::MatrixXd g = model::resample(d, period * stride);
    for (Eigen::Index k = 1; k < g.rows(); ++k) gt_jump = std::max(gt_jump, (g.row(k) - g.row(k - 1)).norm());
  }
  const double rf = std::sqrt(se_f / n), rp = std::sqrt(se_p / n), cover = double(inside) / double(points);
  const double gated_share = double(gated) / double(points / 2);
  std::printf("[ letters b -> a, 40 train / %zu test, %s, trained in %.1f s ] RMSE: filtered %.4f, prior mean %.4f; "
              "largest step-to-step jump of the target %.4f (ground truth %.4f); inside the 95 %% band %.3f; "
              "gated %.2f %% of the samples\n",
              Hte.size(), cfg, train_s, rf, rp, jump, gt_jump, cover, 100.0 * gated_share);
  EXPECT_TRUE(std::isfinite(rf));
  EXPECT_LT(rf, 5.0 * rp) << "the filter diverged";
  EXPECT_GT(cover, 0.0);
  if (improved) {  // better than the prior mean and than the online iProMP reference (0.039)
    EXPECT_LT(rf, 0.5 * rp);
    EXPECT_LT(rf, 0.039);
    EXPECT_GT(cover, 0.5);  // over-confident at Σ_π = 0: docs/model.md "Style state"
    EXPECT_LE(gated_share, 0.005);  // clean held-out data: the gate's false alarms (issue 17)
  }
  }
}
