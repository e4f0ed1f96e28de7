// The novelty test (recognise/novelty_monitor.hpp): its moving averages against the offline
// filter (model::filter_sequence, another path through the tracker) with the average written
// out here; the veto rule (its task must explain the motion best); a hand-over explained by its own task's filter and a motion of
// neither task explained by none; bad inputs. (observe() allocation-free: the task-switching
// loop's NoAllocation test runs it in prepare().)
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "../model/model_fixture.hpp"
#include "tandem/core/chi_square.hpp"
#include "tandem/core/error.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "tandem/recognise/novelty_monitor.hpp"

using namespace tandem;
using namespace tandem::recognise;

namespace {

Eigen::MatrixXd shipped(int task, int i) {
  static const io::Manifest m = io::load_manifest(test::synthetic_manifest());
  return model::resample(io::load_task(m, task).human[static_cast<size_t>(i)], test::small_bundle().period);
}

// The stream stepping back: the hand's x mirrored about its start (the hand-overs reach -x).
Eigen::MatrixXd stepping_back(const Eigen::MatrixXd& P) {
  Eigen::MatrixXd Q = P;
  Q.col(0) = 2.0 * P(0, 0) - P.col(0).array();
  return Q;
}

}  // namespace

TEST(NoveltyMonitor, AveragesAreTheOfflineFiltersScaledNisAveragedOverTime) {
  const model::Bundle& b = test::small_bundle();
  const Eigen::MatrixXd obs = shipped(1, 2);
  const NoveltyOptions opt;
  NoveltyMonitor mon(b, opt);
  const double thr = chi_square_quantile_upper(0.01, b.obs_dim());
  EXPECT_DOUBLE_EQ(mon.threshold(), thr);
  const double w = 1.0 - std::exp(-b.period / opt.time_constant_s);
  for (int c = 0; c < mon.tasks(); ++c) {
    const auto& t = b.tasks[static_cast<size_t>(c)];
    const model::FilteredSequence ref =
        model::filter_sequence(t, obs, Eigen::MatrixXd::Zero(b.obs_dim(), b.obs_dim()), t.gate(b.period));
    NoveltyMonitor m(b, opt);
    double avg = 0.0;
    for (Eigen::Index k = 0; k < obs.rows(); ++k) {
      ASSERT_TRUE(m.observe(3.0 + b.period * static_cast<double>(k), obs.row(k).transpose(),
                            Eigen::MatrixXd::Zero(b.obs_dim(), b.obs_dim())));
      if (k == 0) continue;  // the prior: no update
      const double r = std::min(ref.nis(k) / t.nis_scale, 2.0 * thr);
      avg = k == 1 ? r : avg + w * (r - avg);
      ASSERT_NEAR(m.average(c), avg, 1e-9 * (1.0 + avg)) << "task " << c << " step " << k;
    }
  }
}

TEST(NoveltyMonitor, ItsOwnTaskExplainsAHandOverAndNoTaskExplainsSteppingBack) {
  const model::Bundle& b = test::small_bundle();
  const Eigen::MatrixXd Z = Eigen::MatrixXd::Zero(3, 3);
  for (int task = 0; task < 2; ++task) {
    const Eigen::MatrixXd own = shipped(task, 3), back = stepping_back(own);
    NoveltyMonitor a(b), n(b);
    double worst_own = 0.0, best_back = 1e300;
    for (Eigen::Index k = 0; k < own.rows(); ++k) {
      a.observe(b.period * static_cast<double>(k), own.row(k).transpose(), Z);
      n.observe(b.period * static_cast<double>(k), back.row(k).transpose(), Z);
      worst_own = std::max(worst_own, a.average(task));
    }
    for (int c = 0; c < 2; ++c) best_back = std::min(best_back, n.average(c));
    std::printf("task %d: own stream's largest average %.2f, stepping back's smallest at the end %.2f (threshold %.2f)\n",
                task, worst_own, best_back, a.threshold());
    EXPECT_LE(worst_own, a.threshold());
    EXPECT_TRUE(a.explains(task));
    EXPECT_GT(best_back, n.threshold());
    EXPECT_FALSE(n.explains(0));
    EXPECT_FALSE(n.explains(1));
    // The rule: not explained, a new decision is held back; one taken stays.
    EXPECT_EQ(n.veto(task, kUnknownTask), kUnknownTask);
    EXPECT_EQ(n.veto(task, task), task);
    EXPECT_EQ(n.veto(kUnknownTask, task), kUnknownTask);
    EXPECT_EQ(a.veto(task, kUnknownTask), task);
  }
}

// The rule written out at every step of the shipped hand-overs: a new decision for c is taken
// iff c's average is at most the threshold and every other task's exceeds it by at least
// margin_sds · margin(c) — the default 0 (no other task's average is smaller) and 1. The streams
// must hold steps where a task explains the motion but another explains it better (there the
// rule differs from "c explains"), or this test would check nothing new.
TEST(NoveltyMonitor, ANewDecisionNeedsItsTaskToExplainTheMotionBest) {
  const model::Bundle& b = test::small_bundle();
  const Eigen::MatrixXd Z = Eigen::MatrixXd::Zero(3, 3);
  int explained_not_best = 0, checked = 0;
  for (double margin_sds : {NoveltyOptions{}.margin_sds, 1.0}) {
    for (int task = 0; task < 2; ++task)
      for (int i : {0, 4, 7}) {
        const Eigen::MatrixXd obs = shipped(task, i);
        NoveltyOptions opt;
        opt.margin_sds = margin_sds;
        NoveltyMonitor m(b, opt);
        const double tau = NoveltyOptions{}.time_constant_s;
        for (Eigen::Index k = 0; k < obs.rows(); ++k) {
          m.observe(b.period * static_cast<double>(k), obs.row(k).transpose(), Z);
          // The margin written out: the sd of an exponential average of weight w (w = 1 for the
          // first update, then 1 − e^{−Δt/τ}) of an AR(1) series of the task's measured variance
          // and autocorrelation per step (the poses are one filter step apart); 0 before any update.
          const double w = k <= 1 ? 1.0 : 1.0 - std::exp(-b.period / tau);
          for (int c = 0; c < 2; ++c) {
            const model::TaskModel& t = b.tasks[static_cast<size_t>(c)];
            ASSERT_GT(t.novelty_variance, 0.0);  // measured at training
            const double a = t.novelty_autocorrelation * (1.0 - w);
            const double margin = k == 0 ? 0.0 : std::sqrt(t.novelty_variance * w / (2.0 - w) * (1.0 + a) / (1.0 - a));
            ASSERT_NEAR(m.margin(c), margin, 1e-12 * (1.0 + margin));
          }
          for (int c = 0; c < 2; ++c) {
            const double own = m.average(c), other = m.average(1 - c), margin = m.margin(c);
            const bool take = own <= m.threshold() && own + margin_sds * margin <= other;
            ASSERT_EQ(m.veto(c, kUnknownTask), take ? c : kUnknownTask) << "task " << task << " stream " << i << " step " << k;
            ASSERT_EQ(m.veto(c, c), c);  // taken, it stays
            explained_not_best += own <= m.threshold() && other < own + margin_sds * margin;
            ++checked;
          }
        }
      }
  }
  std::printf("novelty rule: %d of %d (step, task) cases explained but not best\n", explained_not_best, checked);
  EXPECT_GT(explained_not_best, 0);
}

// The margin is the standard deviation of the moving average: checked by Monte Carlo on the
// exponential average, at the weight of 20 Hz poses, of independent χ²_3 draws (the formula
// without a measured noise) and of a Gaussian AR(1) series of the autocorrelation measured on
// the hand-overs (novelty_margin with ρ > 0).
TEST(NoveltyMonitor, TheMarginIsTheAveragesStandardDeviation) {
  const double w = 1.0 - std::exp(-0.05 / NoveltyOptions{}.time_constant_s);
  std::mt19937_64 rng(7);
  std::chi_squared_distribution<double> chi2(3.0);
  std::normal_distribution<double> normal;
  const double rho = 0.94, var = 20.0;
  double a = 3.0, s1 = 0.0, s2 = 0.0, x = 0.0, b = 0.0, t1 = 0.0, t2 = 0.0;
  const int burn = 1000, n = test::kSmallWorkload ? 200000 : 1000000;
  for (int i = 0; i < burn + n; ++i) {
    a += w * (chi2(rng) - a);
    x = rho * x + std::sqrt(var * (1.0 - rho * rho)) * normal(rng);
    b += w * (x - b);
    if (i >= burn) {
      s1 += a;
      s2 += a * a;
      t1 += b;
      t2 += b * b;
    }
  }
  const double mean = s1 / n, sd = std::sqrt(s2 / n - mean * mean);
  const double margin = std::sqrt(2.0 * 3.0 * w / (2.0 - w));
  std::printf("novelty margin at 20 Hz: %.4f, Monte Carlo sd of the average %.4f (mean %.3f)\n", margin, sd, mean);
  EXPECT_NEAR(mean, 3.0, 0.03);
  EXPECT_NEAR(sd / margin, 1.0, 0.03);
  EXPECT_NEAR(novelty_margin(6.0, 0.0, w), margin, 1e-15);
  const double bm = t1 / n, bsd = std::sqrt(t2 / n - bm * bm), ar = novelty_margin(var, rho, w);
  std::printf("AR(1) rho %.2f: margin %.4f, Monte Carlo sd %.4f\n", rho, ar, bsd);
  EXPECT_NEAR(bsd / ar, 1.0, 0.05);
  EXPECT_GT(ar, 1.5 * std::sqrt(var * w / (2.0 - w)));  // the correlation matters
}

TEST(NoveltyMonitor, BadInputsChangeNothing) {
  const model::Bundle& b = test::small_bundle();
  NoveltyMonitor m(b);
  const Eigen::MatrixXd Z = Eigen::MatrixXd::Zero(3, 3);
  EXPECT_THROW(m.observe(0.0, Eigen::VectorXd::Zero(2), Z), Error);
  EXPECT_THROW(NoveltyMonitor(b, NoveltyOptions{0.0, 0.5}), Error);
  EXPECT_THROW(NoveltyMonitor(b, NoveltyOptions{0.01, -1.0}), Error);
  EXPECT_THROW(NoveltyMonitor(b, NoveltyOptions{0.01, 0.5, -1.0}), Error);
  EXPECT_THROW(NoveltyMonitor(b, NoveltyOptions{0.01, 0.5, std::nan("")}), Error);
  const Eigen::MatrixXd obs = shipped(0, 1);
  Eigen::VectorXd y = obs.row(0).transpose();
  EXPECT_TRUE(m.observe(0.0, y, Z));
  y(1) = std::nan("");
  EXPECT_FALSE(m.observe(b.period, y, Z));  // skipped, nothing changed
  EXPECT_EQ(m.average(0), 0.0);
  EXPECT_FALSE(m.observe(0.01 * b.period, obs.row(1).transpose(), Z));  // step 0 again
}
