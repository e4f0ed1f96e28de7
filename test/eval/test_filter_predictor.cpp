// tandem's GP-ADF filter behind the online protocol (FilterPredictor): with one sample per step
// it is model::filter_sequence bit for bit; with a stride it is the hand-written sequence of
// filter::predict through the unobserved steps and filter::step on the observed ones.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "model/model_fixture.hpp"
#include "tandem/core/error.hpp"
#include "tandem/eval/evaluation.hpp"
#include "tandem/eval/filter_bank_predictor.hpp"
#include "tandem/eval/filter_predictor.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/io/manifest.hpp"
#include "tandem/model/sequence_filter.hpp"

using namespace tandem;

namespace {

// A shipped synthetic hand-over's human, resampled onto the bundle's step grid.
Eigen::MatrixXd human_obs(double period) {
  io::CsvSchema s;
  s.position_columns = {"hand_x", "hand_y", "hand_z"};
  s.time_column = "t_s";
  const io::Demonstration d =
      io::load_demonstration_csv(test::data_dir() + "/synthetic_handover/handover_mid_03.csv", s);
  return model::resample(d, period);
}

bool same(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() && (a.array() == b.array()).all();
}

}  // namespace

TEST(FilterPredictor, OneSamplePerStepIsFilterSequenceBitForBit) {
  const model::Bundle& b = test::small_bundle();
  const model::TaskModel& task = b.tasks[0];
  const Eigen::MatrixXd obs = human_obs(b.period);
  const int T = static_cast<int>(obs.rows()), Q = b.joints();
  const model::FilteredSequence ref = model::filter_sequence(task, obs, Eigen::MatrixXd::Zero(3, 3), task.gate(b.period));

  eval::Episode e;
  e.source = "handover_mid_03";
  e.time = Eigen::VectorXd::LinSpaced(T, 0.0, b.period * (T - 1));
  e.human = obs;
  e.robot = ref.mean.leftCols(Q);  // truth irrelevant here
  eval::FilterPredictor p(task, b.period, Q);
  EXPECT_NE(p.name().find("phase estimated"), std::string::npos);
  std::vector<eval::EpisodeTrace> tr;
  eval::run_online(p, {e}, eval::OnlineProtocol{}, &tr);
  EXPECT_TRUE(same(tr[0].mean, ref.mean.leftCols(Q)));
  EXPECT_TRUE(same(tr[0].sd, ref.sd.leftCols(Q)));
  EXPECT_EQ(p.updates(), T - 1);  // step 0 is the initial belief, as in filter_sequence
  EXPECT_EQ(p.failed_steps(), 0);
}

// `tandem evaluate --gate-false-alarm / --gate-phase-slip` (EvaluationOptions, set_gate_settings):
// the predictor then runs filter_sequence's tracker with the task's gate at those values, bit for
// bit; on a person at twice the speed the three gates differ.
TEST(FilterPredictor, GateSettingsAreTheTasksGateWithThoseValues) {
  const model::Bundle& b = test::small_bundle();
  const model::TaskModel& task = b.tasks[0];
  // The first demonstration of the first task (as FastPerson.* of test/filter/test_phase_slip.cpp).
  const Eigen::MatrixXd all =
      model::resample(io::load_task(io::load_manifest(test::synthetic_manifest()), 0).human[0], b.period);
  Eigen::MatrixXd obs((all.rows() + 1) / 2, all.cols());
  for (Eigen::Index k = 0; k < obs.rows(); ++k) obs.row(k) = all.row(2 * k);
  const int T = static_cast<int>(obs.rows()), Q = b.joints();
  eval::Episode e;
  e.source = "a shipped hand-over at 2x";
  e.time = Eigen::VectorXd::LinSpaced(T, 0.0, b.period * (T - 1));
  e.human = obs;
  e.robot = Eigen::MatrixXd::Zero(T, Q);
  std::vector<Eigen::MatrixXd> means;
  for (const auto& [alpha, slip] : {std::pair{1e-4, 0.5}, std::pair{1e-4, 0.0}, std::pair{0.0, 0.5}}) {
    const model::FilteredSequence ref = model::filter_sequence(
        task, obs, Eigen::MatrixXd::Zero(3, 3),
        task.gate(b.period, alpha, filter::InnovationGate::kDefaultReacquireS,
                  filter::InnovationGate::kDefaultJumpFactor, slip));
    eval::FilterPredictor p(task, b.period, Q);
    p.set_gate_settings(alpha, slip);
    std::vector<eval::EpisodeTrace> tr;
    eval::run_online(p, {e}, eval::OnlineProtocol{}, &tr);
    EXPECT_TRUE(same(tr[0].mean, ref.mean.leftCols(Q))) << alpha << " " << slip;
    EXPECT_EQ(p.gated(), ref.gated) << alpha << " " << slip;
    means.push_back(tr[0].mean);
  }
  EXPECT_FALSE(same(means[0], means[1]));  // the phase slip matters here
  EXPECT_FALSE(same(means[1], means[2]));  // and so does the gate
  eval::FilterPredictor p(task, b.period, Q);
  EXPECT_THROW(p.set_gate_settings(0.7, 0.5), Error);
  EXPECT_THROW(p.set_gate_settings(1e-4, 1.5), Error);
  eval::EvaluationOptions o;
  EXPECT_TRUE(o.validate().empty());
  o.gate_phase_slip = -0.1;
  EXPECT_FALSE(o.validate().empty());
}

TEST(FilterPredictor, StrideIsPredictThroughTheGapsAndStepOnTheSamples) {
  const model::Bundle& b = test::small_bundle();
  const model::TaskModel& task = b.tasks[1];
  const Eigen::MatrixXd obs = human_obs(b.period);
  const int T = static_cast<int>(obs.rows()), Q = b.joints(), stride = 5;
  const Eigen::Vector3d var(1e-4, 4e-4, 9e-4);

  // By hand.
  filter::GpAdfWorkspace ws(*task.filter);
  Eigen::VectorXd m = task.initial_mean;
  Eigen::MatrixXd P = task.initial_cov;
  Eigen::MatrixXd hand_mean(T, Q), hand_sd(T, Q);
  Eigen::MatrixXd Sigma = Eigen::MatrixXd::Zero(3, 3);
  Sigma.diagonal() = var;
  for (int k = 0; k < T; ++k) {
    if (k > 0) {
      if (k % stride == 0) {
        ASSERT_TRUE(filter::step(*task.filter, ws, m, P, obs.row(k).transpose(), Sigma).ok());
      } else {
        ASSERT_TRUE(filter::predict(*task.filter, ws, m, P, m, P).ok());
      }
    }
    hand_mean.row(k) = m.head(Q).transpose();
    hand_sd.row(k) = P.diagonal().head(Q).cwiseSqrt().transpose();
  }

  // Through the predictor, in both orders of command and observe, and with the samples' times
  // jittered by up to 0.4 steps (they map to round(t / period)).
  for (int order = 0; order < 2; ++order) {
    eval::FilterPredictor p(task, b.period, Q);
    // handover_mid's human through handover_low's filter: the gate would (rightly) turn some of
    // its samples away; this test is about the stride, so the by-hand filter has no gate.
    p.set_gate(filter::InnovationGate::off());
    p.reset(123.0);  // the duration is ignored
    Eigen::MatrixXd mean(T, Q), sd(T, Q);
    Eigen::VectorXd cm(Q), cs(Q);
    for (int k = 0; k < T; ++k) {
      const double t = k * b.period, ts = (k + (k % 2 ? 0.4 : -0.4)) * b.period;
      const bool due = k % stride == 0;
      if (order == 1) p.command(t, cm, cs);  // predicts to k first; the update must redo step k
      if (due) {
        EXPECT_EQ(p.observe(ts, obs.row(k).transpose(), var), k > 0) << k;
      }
      p.command(t, cm, cs);
      mean.row(k) = cm.transpose();
      sd.row(k) = cs.transpose();
    }
    EXPECT_TRUE(same(mean, hand_mean)) << "order " << order;
    EXPECT_TRUE(same(sd, hand_sd)) << "order " << order;
    EXPECT_EQ(p.updates(), (T - 1) / stride);
    EXPECT_EQ(p.belief_step(), T - 1);
  }
}

// The step-limiter option: every command moves by at most limit × ρ_k / ρ̄ from the previous
// step's, also when a step is commanded twice (before and after its update); a limit no step
// reaches changes nothing; 0 turns it off.
TEST(FilterPredictor, StepLimitBoundsEveryCommandStep) {
  const model::Bundle& b = test::small_bundle();
  const model::TaskModel& task = b.tasks[0];
  const Eigen::MatrixXd obs = human_obs(b.period);
  const int T = static_cast<int>(obs.rows()), Q = b.joints(), stride = 5, i_rate = b.layout.rate_index();
  const double rbar = task.initial_mean(i_rate), lim = 0.004;
  const Eigen::Vector3d var = Eigen::Vector3d::Zero();
  auto run = [&](double limit, Eigen::MatrixXd& mean, Eigen::VectorXd& rho) {
    eval::FilterPredictor p(task, b.period, Q);
    p.set_step_limit(limit, i_rate, rbar);
    EXPECT_NE(p.name().find(limit > 0 ? "step limit" : "phase estimated"), std::string::npos);
    mean.resize(T, Q);
    rho.resize(T);
    Eigen::VectorXd cm(Q), cs(Q);
    for (int k = 0; k < T; ++k) {
      const double t = k * b.period;
      p.command(t, cm, cs);  // before the sample
      if (k % stride == 0) p.observe(t, obs.row(k).transpose(), var);
      p.command(t, cm, cs);
      mean.row(k) = cm.transpose();
      rho(k) = p.belief_mean()(i_rate);
    }
  };
  Eigen::MatrixXd raw, limited, huge;
  Eigen::VectorXd rho_raw, rho, rho_huge;
  run(0.0, raw, rho_raw);
  run(lim, limited, rho);
  run(1e6, huge, rho_huge);
  EXPECT_TRUE(same(huge, raw));
  EXPECT_TRUE(same(rho, rho_raw));  // the belief itself is not limited
  double raw_max = 0.0;
  int limited_steps = 0;
  for (int k = 1; k < T; ++k) {
    const double d = (limited.row(k) - limited.row(k - 1)).norm(), bound = lim * rho(k) / rbar;
    EXPECT_LE(d, bound * (1 + 1e-12)) << k;
    limited_steps += d > 0.999 * bound;
    raw_max = std::max(raw_max, (raw.row(k) - raw.row(k - 1)).norm());
  }
  EXPECT_GT(raw_max, 2 * lim);  // the limit did bind
  EXPECT_GT(limited_steps, 0);
  eval::FilterPredictor p(task, b.period, Q);
  EXPECT_THROW(p.set_step_limit(0.1, -1, rbar), Error);
  EXPECT_THROW(p.set_step_limit(0.1, i_rate, 0.0), Error);
  EXPECT_THROW(p.set_step_limit(std::nan(""), i_rate, rbar), Error);
}

TEST(FilterPredictor, StaleOrBadSamplesChangeNothing) {
  const model::Bundle& b = test::small_bundle();
  const model::TaskModel& task = b.tasks[0];
  const Eigen::MatrixXd obs = human_obs(b.period);
  const int Q = b.joints();
  eval::FilterPredictor p(task, b.period, Q);
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  EXPECT_EQ(p.step_of(2.4 * b.period), 2);
  EXPECT_EQ(p.step_of(2.6 * b.period), 3);
  EXPECT_EQ(p.step_of(-1.0), 0);
  ASSERT_TRUE(p.observe(3 * b.period, obs.row(3).transpose(), zero));
  const Eigen::VectorXd m = p.belief_mean();
  const Eigen::MatrixXd P = p.belief_cov();
  EXPECT_FALSE(p.observe(3 * b.period, obs.row(3).transpose(), zero));  // step already updated
  EXPECT_FALSE(p.observe(2 * b.period, obs.row(2).transpose(), zero));  // an earlier step
  EXPECT_EQ(p.skipped(), 2);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(p.observe(4 * b.period, Eigen::Vector3d(nan, 0, 0), zero));
  EXPECT_FALSE(p.observe(4 * b.period, obs.row(4).transpose(), Eigen::Vector3d(-1, 0, 0)));
  EXPECT_FALSE(p.observe(nan, obs.row(4).transpose(), zero));
  EXPECT_THROW(p.observe(4 * b.period, Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()), Error);
  Eigen::VectorXd small(Q - 1), sd(Q);
  EXPECT_THROW(p.command(4 * b.period, small, sd), Error);
  EXPECT_TRUE(same(p.belief_mean(), m));
  EXPECT_TRUE(same(p.belief_cov(), P));
  EXPECT_EQ(p.belief_step(), 3);
  EXPECT_THROW(eval::FilterPredictor(task, 0.0, Q), Error);
  EXPECT_THROW(eval::FilterPredictor(task, b.period, task.filter->state_dim() + 1), Error);
  model::TaskModel empty;
  EXPECT_THROW(eval::FilterPredictor(empty, b.period, Q), Error);
}

// The progressive-update option of the predictor: the task's filter with the option, the same
// sequence as filter::step with that model; the original task is not changed.
TEST(FilterPredictor, ProgressiveOptionRunsTheModelWithTheOption) {
  const model::Bundle& b = test::small_bundle();
  const model::TaskModel& task = b.tasks[0];
  const Eigen::MatrixXd obs = human_obs(b.period);
  const int T = static_cast<int>(obs.rows()), Q = b.joints(), stride = 5;
  const filter::ProgressiveUpdate opt{4, 1.0};
  filter::GpAdfModel prog(*task.filter);
  prog.set_progressive(opt);
  filter::GpAdfWorkspace ws(prog);
  Eigen::VectorXd m = task.initial_mean;
  Eigen::MatrixXd P = task.initial_cov;
  const Eigen::MatrixXd Z = Eigen::MatrixXd::Zero(3, 3);
  Eigen::MatrixXd hand(T, Q);
  long subs = 0;
  for (int k = 0; k < T; ++k) {
    if (k > 0) {
      if (k % stride == 0) {
        ASSERT_TRUE(filter::step(prog, ws, m, P, obs.row(k).transpose(), Z).ok());
        subs += ws.sub_updates;
      } else {
        ASSERT_TRUE(filter::predict(prog, ws, m, P, m, P).ok());
      }
    }
    hand.row(k) = m.head(Q).transpose();
  }
  eval::FilterPredictor p(task, b.period, Q);
  p.set_progressive(opt);
  eval::Episode e;
  e.source = "handover_mid_03";
  e.time = Eigen::VectorXd::LinSpaced(T, 0.0, b.period * (T - 1));
  e.human = obs;
  e.robot = hand;
  eval::OnlineProtocol pr;
  pr.stride = stride;
  std::vector<eval::EpisodeTrace> tr;
  eval::run_online(p, {e}, pr, &tr);
  EXPECT_TRUE(same(tr[0].mean, hand));
  EXPECT_EQ(p.sub_updates(), subs);
  EXPECT_GT(p.sub_updates(), p.updates());  // some updates were split
  EXPECT_FALSE(task.filter->progressive().on());
  EXPECT_THROW(p.set_progressive(filter::ProgressiveUpdate{0, 1.0}), Error);
}

// The speed bank: one speed 1 is the plain filter; in general its members are the task with the
// initial rate (row and column of P_0) scaled by c_k, its weights the normalised prior times the
// members' evidence, its command the mixture's mean and sd.
TEST(FilterBankPredictor, MixtureOfSpeedHypothesesByTheirEvidence) {
  const model::Bundle& b = test::small_bundle();
  const model::TaskModel& task = b.tasks[0];
  const Eigen::MatrixXd obs = human_obs(b.period);
  const int T = static_cast<int>(obs.rows()), Q = b.joints(), i_rate = b.layout.rate_index();
  eval::Episode e;
  e.source = "handover_mid_03";
  e.time = Eigen::VectorXd::LinSpaced(T, 0.0, b.period * (T - 1));
  e.human = obs;
  e.robot = Eigen::MatrixXd::Zero(T, Q);
  eval::OnlineProtocol pr;
  pr.stride = 3;

  eval::FilterPredictor single(task, b.period, Q);
  eval::FilterBankPredictor one(task, b.period, Q, i_rate, {1.0}, {5.0});
  std::vector<eval::EpisodeTrace> ts, to;
  eval::run_online(single, {e}, pr, &ts);
  eval::run_online(one, {e}, pr, &to);
  EXPECT_TRUE(same(ts[0].mean, to[0].mean));
  EXPECT_LE((ts[0].sd - to[0].sd).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_NEAR(single.log_evidence(), one.member(0).log_evidence(), 0.0);

  const std::vector<double> c{0.8, 1.0, 1.25}, prior{1.0, 2.0, 1.0};
  eval::FilterBankPredictor bank(task, b.period, Q, i_rate, c, prior);
  ASSERT_EQ(bank.members(), 3);
  for (int k = 0; k < 3; ++k) {
    const model::TaskModel& t = bank.member(k).task();
    EXPECT_DOUBLE_EQ(t.initial_mean(i_rate), c[k] * task.initial_mean(i_rate));
    EXPECT_DOUBLE_EQ(t.initial_cov(i_rate, i_rate), c[k] * c[k] * task.initial_cov(i_rate, i_rate));
    EXPECT_DOUBLE_EQ(t.initial_cov(0, i_rate), c[k] * task.initial_cov(0, i_rate));
    EXPECT_TRUE(same(t.initial_cov.topLeftCorner(i_rate, i_rate), task.initial_cov.topLeftCorner(i_rate, i_rate)));
  }
  std::vector<eval::EpisodeTrace> tb;
  eval::run_online(bank, {e}, pr, &tb);
  Eigen::VectorXd cm(Q), cs(Q);
  const double t_end = b.period * (T - 1);
  bank.command(t_end, cm, cs);
  Eigen::Vector3d w;
  for (int k = 0; k < 3; ++k) w(k) = prior[k] / 4.0 * std::exp(bank.member(k).log_evidence() - bank.member(1).log_evidence());
  w /= w.sum();
  EXPECT_LE((bank.weights() - w).cwiseAbs().maxCoeff(), 1e-12);
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(Q), m2 = Eigen::VectorXd::Zero(Q);
  for (int k = 0; k < 3; ++k) {
    const Eigen::VectorXd mu = bank.member(k).belief_mean().head(Q);
    const Eigen::VectorXd v = bank.member(k).belief_cov().diagonal().head(Q);
    mean += w(k) * mu;
    m2 += w(k) * (v + mu.cwiseAbs2());
  }
  EXPECT_LE((cm - mean).cwiseAbs().maxCoeff(), 1e-12);
  for (int q = 0; q < Q; ++q) EXPECT_NEAR(cs(q), std::sqrt(m2(q) - mean(q) * mean(q)), 1e-9) << q;
  EXPECT_TRUE(same(tb[0].mean.bottomRows(1), cm.transpose()));

  EXPECT_THROW(eval::FilterBankPredictor(task, b.period, Q, i_rate, {}, {}), Error);
  EXPECT_THROW(eval::FilterBankPredictor(task, b.period, Q, i_rate, {1.0, 2.0}, {1.0}), Error);
  EXPECT_THROW(eval::FilterBankPredictor(task, b.period, Q, i_rate, {0.0}, {1.0}), Error);
  EXPECT_THROW(eval::FilterBankPredictor(task, b.period, Q, i_rate, {1.0}, {-1.0}), Error);
  EXPECT_THROW(eval::FilterBankPredictor(task, b.period, Q, 99, {1.0}, {1.0}), Error);
  EXPECT_THROW(one.command(0.0, cm.head(1), cs), Error);
}
