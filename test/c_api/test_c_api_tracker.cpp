// The C API's tracker, recognizer, names and mixed-target filter against independent
// references: the preview against predict-only steps of a second tracker and against
// filter::lookahead; the command between two steps against the first-order hold written out;
// stale, early and invalid calls against "nothing changed"; the online recognizer against the
// C++ recognizer's whole-stream result; tandem_filter_create_ex against the model's own filter.
// (Bit-for-bit equality with the daemon: test/filter/test_tracker_users.cpp, TheCApisTracker,
// and the C example's comparison with `tandem predict`, test/c_api/compare_follow.py.)
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <vector>

#include "recognizer_model_fixture.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/model/training.hpp"
#include "tandem/tandem.h"

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

namespace {

struct CApiTracker : ::testing::Test {
  tandem::test::TempFile file{"tracker.json", ""};
  tandem::model::Bundle bundle = tandem::test::small_bundle();
  tandem_model* model = nullptr;
  int D = 0, F = 0, J = 0;
  double period = 0.0;
  RowMajor Sp;

  void SetUp() override {
    tandem::model::save_bundle(bundle, file.path());
    ASSERT_EQ(tandem_model_load(file.path().c_str(), &model), TANDEM_OK) << tandem_last_error();
    ASSERT_EQ(tandem_model_dims(model, &D, &F, nullptr), TANDEM_OK);
    ASSERT_EQ(tandem_model_joints(model, &J, &period), TANDEM_OK);
    Sp = 1e-6 * RowMajor::Identity(F, F);
  }
  void TearDown() override { tandem_model_destroy(model); }
  Eigen::VectorXd pose(int k) const {
    Eigen::VectorXd pi(F);
    pi << 0.95 - 0.04 * k, -0.3 + 0.005 * k, 0.1 + 0.01 * k;
    return pi;
  }
  tandem_tracker* make(int observations) const {
    tandem_tracker* tr = nullptr;
    EXPECT_EQ(tandem_tracker_create(model, nullptr, &tr), TANDEM_OK) << tandem_last_error();
    for (int k = 0; k < observations; ++k) {
      const Eigen::VectorXd pi = pose(k);
      const int st = tandem_tracker_observe(tr, period * k, pi.data(), Sp.data(), nullptr);
      EXPECT_TRUE(st == TANDEM_OK || st == TANDEM_GATED) << tandem_last_error();
    }
    return tr;
  }
};

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

}  // namespace

TEST_F(CApiTracker, DimensionsNamesAndAbi) {
  EXPECT_EQ(tandem_abi_version(), TANDEM_ABI_VERSION);
  EXPECT_EQ(J, bundle.joints());
  EXPECT_EQ(period, bundle.period);
  const std::vector<std::string> names = bundle.layout.names(bundle.robot_dofs);
  ASSERT_EQ(static_cast<int>(names.size()), D);
  for (int i = 0; i < D; ++i) EXPECT_EQ(tandem_model_state_name(model, i), names[static_cast<size_t>(i)]);
  for (int i = 0; i < F; ++i) EXPECT_EQ(tandem_model_obs_name(model, i), bundle.human_dofs[static_cast<size_t>(i)]);
  for (int i = 0; i < J; ++i) EXPECT_EQ(tandem_model_joint_name(model, i), bundle.robot_dofs[static_cast<size_t>(i)]);
  EXPECT_EQ(tandem_model_state_name(model, D), nullptr);
  EXPECT_NE(std::string(tandem_last_error()).find("no such index"), std::string::npos);
  EXPECT_EQ(tandem_model_obs_name(model, -1), nullptr);
  EXPECT_EQ(tandem_model_joint_name(nullptr, 0), nullptr);
  tandem_tracker* tr = nullptr;
  ASSERT_EQ(tandem_tracker_create(model, bundle.tasks[1].label.c_str(), &tr), TANDEM_OK);
  int d = 0, f = 0, j = 0;
  double p = 0.0;
  ASSERT_EQ(tandem_tracker_dims(tr, &d, &f, &j, &p), TANDEM_OK);
  EXPECT_EQ(d, D);
  EXPECT_EQ(f, F);
  EXPECT_EQ(j, J);
  EXPECT_EQ(p, period);
  EXPECT_EQ(std::string(tandem_tracker_task(tr)), bundle.tasks[1].label);
  tandem_tracker_destroy(tr);
  tandem_tracker* none = reinterpret_cast<tandem_tracker*>(1);
  EXPECT_EQ(tandem_tracker_create(model, "juggling", &none), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(none, nullptr);
}

// tandem_tracker_modes: one mode for the single filter; with rate modes (the model file's
// rate_modes) M = 2 probabilities that start at the chain's stationary ones, move with the
// observations and sum to 1; NULL and a negative capacity are refused.
TEST_F(CApiTracker, ModesOfTheSingleFilterAndOfRateModes) {
  tandem_tracker* tr = make(5);
  int count = 0;
  double p[4] = {0, 0, 0, 0};
  ASSERT_EQ(tandem_tracker_modes(tr, &count, p, 4), TANDEM_OK);
  EXPECT_EQ(count, 1);
  EXPECT_EQ(p[0], 1.0);
  EXPECT_EQ(tandem_tracker_modes(tr, nullptr, p, 4), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(tandem_tracker_modes(tr, &count, p, -1), TANDEM_E_INVALID_ARGUMENT);
  tandem_tracker_destroy(tr);

  tandem::model::Bundle b = bundle;
  const int ir = b.layout.rate_index();
  ASSERT_GE(ir, 0);
  auto fm = std::make_shared<tandem::filter::GpAdfModel>(*b.tasks[0].filter);
  const tandem::filter::RateModes rm = tandem::model::two_rate_modes(ir, b.tasks[0].initial_mean(ir), 0.2, 1.5, 1.0, 4.0);
  fm->set_rate_modes(rm);
  b.tasks[0].filter = fm;
  tandem::test::TempFile g("modes.json", "");
  tandem::model::save_bundle(b, g.path());
  tandem_model* mm = nullptr;
  ASSERT_EQ(tandem_model_load(g.path().c_str(), &mm), TANDEM_OK) << tandem_last_error();
  ASSERT_EQ(tandem_tracker_create(mm, b.tasks[0].label.c_str(), &tr), TANDEM_OK) << tandem_last_error();
  ASSERT_EQ(tandem_tracker_modes(tr, &count, p, 4), TANDEM_OK);
  EXPECT_EQ(count, 2);
  EXPECT_DOUBLE_EQ(p[1], rm.initial[1]);  // before any observation: the stationary probabilities
  for (int k = 0; k < 12; ++k) {
    const Eigen::VectorXd pi = pose(k);
    const int st = tandem_tracker_observe(tr, period * k, pi.data(), Sp.data(), nullptr);
    ASSERT_TRUE(st == TANDEM_OK || st == TANDEM_GATED) << tandem_last_error();
  }
  double q[1] = {0};
  ASSERT_EQ(tandem_tracker_modes(tr, &count, q, 1), TANDEM_OK);  // capacity 1: only the first
  ASSERT_EQ(tandem_tracker_modes(tr, &count, p, 4), TANDEM_OK);
  EXPECT_EQ(q[0], p[0]);
  EXPECT_NEAR(p[0] + p[1], 1.0, 1e-12);
  EXPECT_NE(p[1], rm.initial[1]);  // the observations moved them
  tandem_tracker_destroy(tr);
  tandem_model_destroy(mm);
}

// preview(k) = the belief after k predict-only steps (a second tracker, tandem_tracker_predict)
// = filter::lookahead of the belief; the belief is unchanged by it.
TEST_F(CApiTracker, PreviewIsPredictOnlyStepsAndChangesNothing) {
  tandem_tracker* tr = make(8);
  tandem_tracker* twin = make(8);
  const int K = 12;
  std::vector<double> mean(static_cast<size_t>(K * J)), sd(mean.size());
  Eigen::VectorXd m0(D), m1(D);
  RowMajor P0(D, D), P1(D, D);
  long step0 = -1, step1 = -1;
  ASSERT_EQ(tandem_tracker_belief(tr, &step0, nullptr, nullptr, m0.data(), P0.data()), TANDEM_OK);
  ASSERT_EQ(tandem_tracker_preview(tr, K, mean.data(), sd.data()), TANDEM_OK) << tandem_last_error();
  ASSERT_EQ(tandem_tracker_belief(tr, &step1, nullptr, nullptr, m1.data(), P1.data()), TANDEM_OK);
  EXPECT_EQ(step0, 7);
  EXPECT_EQ(step1, 7);
  EXPECT_EQ(std::memcmp(m0.data(), m1.data(), sizeof(double) * static_cast<size_t>(D)), 0);
  EXPECT_EQ(std::memcmp(P0.data(), P1.data(), sizeof(double) * static_cast<size_t>(D * D)), 0);

  // The independent reference: filter::lookahead on the C++ model from the same belief.
  const tandem::filter::GpAdfModel& fm = *bundle.tasks[0].filter;
  tandem::filter::GpAdfWorkspace ws(fm);
  Eigen::MatrixXd means(D, K), covs(D, K * D);
  ASSERT_TRUE(tandem::filter::lookahead(fm, ws, m0, Eigen::MatrixXd(P0), means, covs).ok());
  for (int j = 0; j < K; ++j) {
    tandem_step_info info{};
    ASSERT_EQ(tandem_tracker_predict(twin, period * (8 + j), &info), TANDEM_OK) << tandem_last_error();
    EXPECT_EQ(info.step, 8 + j);
    EXPECT_EQ(info.predicted, 1);
    Eigen::VectorXd mt(D);
    RowMajor Pt(D, D);
    ASSERT_EQ(tandem_tracker_belief(twin, nullptr, nullptr, nullptr, mt.data(), Pt.data()), TANDEM_OK);
    for (int i = 0; i < J; ++i) {
      const double m = mean[static_cast<size_t>(j * J + i)], s = sd[static_cast<size_t>(j * J + i)];
      EXPECT_TRUE(same_bits(m, mt(i))) << "step +" << j + 1 << " joint " << i;
      EXPECT_TRUE(same_bits(s, std::sqrt(std::max(0.0, Pt(i, i))))) << "step +" << j + 1 << " joint " << i;
      EXPECT_TRUE(same_bits(m, means(i, j)));
    }
  }
  // Without observations the phase's uncertainty grows (the twin's belief after K predictions).
  const int s = bundle.layout.phase_index();
  ASSERT_GE(s, 0);
  RowMajor Pk(D, D);
  ASSERT_EQ(tandem_tracker_belief(twin, nullptr, nullptr, nullptr, nullptr, Pk.data()), TANDEM_OK);
  EXPECT_GT(Pk(s, s), P0(s, s));
  tandem_tracker_counts n{};
  ASSERT_EQ(tandem_tracker_counts_get(twin, &n), TANDEM_OK);
  EXPECT_EQ(n.predictions, K);
  // Out of range: a status, the outputs untouched.
  std::vector<double> keep(mean);
  EXPECT_EQ(tandem_tracker_preview(tr, 0, mean.data(), sd.data()), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(tandem_tracker_preview(tr, TANDEM_PREVIEW_MAX + 1, mean.data(), sd.data()), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(mean, keep);
  tandem_tracker_destroy(tr);
  tandem_tracker_destroy(twin);
}

// Between two steps the command is the hold m_k + α (m̂_{k+1|k} − m_k), m̂ the preview's first
// row; a command past the next step predicts the belief there, and an observation of that step
// still updates it (as after a look-ahead in tandemd); an observation of a past step is stale.
TEST_F(CApiTracker, CommandHoldsPredictsAheadAndStaleChangesNothing) {
  tandem_tracker* tr = make(6);  // belief at step 5
  std::vector<double> next(static_cast<size_t>(J)), nsd(next.size()), mean(next.size()), sd(next.size());
  ASSERT_EQ(tandem_tracker_preview(tr, 1, next.data(), nsd.data()), TANDEM_OK);
  Eigen::VectorXd m(D);
  ASSERT_EQ(tandem_tracker_belief(tr, nullptr, nullptr, nullptr, m.data(), nullptr), TANDEM_OK);
  const double alpha = 0.25;
  ASSERT_EQ(tandem_tracker_command(tr, period * (5 + alpha), mean.data(), sd.data()), TANDEM_OK);
  for (int i = 0; i < J; ++i) {
    const double hold = m(i) + alpha * (next[static_cast<size_t>(i)] - m(i));
    EXPECT_NEAR(mean[static_cast<size_t>(i)], hold, 1e-15 * (1.0 + std::abs(hold)));
  }
  long step = -1;
  int predicted = -1;
  ASSERT_EQ(tandem_tracker_belief(tr, &step, nullptr, &predicted, nullptr, nullptr), TANDEM_OK);
  EXPECT_EQ(step, 5);
  EXPECT_EQ(predicted, 0);
  // Two steps ahead: the belief is predicted to step 7, and the command there is its mean.
  ASSERT_EQ(tandem_tracker_command(tr, period * 7, mean.data(), sd.data()), TANDEM_OK);
  double t = 0.0;
  ASSERT_EQ(tandem_tracker_belief(tr, &step, &t, &predicted, m.data(), nullptr), TANDEM_OK);
  EXPECT_EQ(step, 7);
  EXPECT_EQ(predicted, 1);
  EXPECT_NEAR(t, 7 * period, 1e-12);
  for (int i = 0; i < J; ++i) EXPECT_TRUE(same_bits(mean[static_cast<size_t>(i)], m(i)));
  // A late observation of step 6: stale, nothing changes.
  Eigen::VectorXd pi = pose(6);
  tandem_step_info info{};
  EXPECT_EQ(tandem_tracker_observe(tr, period * 6, pi.data(), Sp.data(), &info), TANDEM_STALE);
  EXPECT_EQ(info.code, 6);
  Eigen::VectorXd after(D);
  ASSERT_EQ(tandem_tracker_belief(tr, &step, nullptr, nullptr, after.data(), nullptr), TANDEM_OK);
  EXPECT_EQ(step, 7);
  EXPECT_EQ(std::memcmp(after.data(), m.data(), sizeof(double) * static_cast<size_t>(D)), 0);
  // The observation of step 7 updates the predicted belief.
  pi = pose(7);
  EXPECT_EQ(tandem_tracker_observe(tr, period * 7, pi.data(), Sp.data(), &info), TANDEM_OK) << tandem_last_error();
  EXPECT_EQ(info.step, 7);
  EXPECT_EQ(info.predicted, 0);
  tandem_tracker_counts n{};
  ASSERT_EQ(tandem_tracker_counts_get(tr, &n), TANDEM_OK);
  EXPECT_EQ(n.stale, 1);
  EXPECT_EQ(n.updates, 6);
  EXPECT_EQ(n.predictions, 2);
  tandem_tracker_destroy(tr);
}

// Bad calls: a status and a message; the belief, the counts and the caller's outputs as they were.
TEST_F(CApiTracker, InvalidCallsChangeNothing) {
  tandem_tracker* tr = nullptr;
  ASSERT_EQ(tandem_tracker_create(model, nullptr, &tr), TANDEM_OK);
  std::vector<double> mean(static_cast<size_t>(J), -7.0), sd(mean);
  EXPECT_EQ(tandem_tracker_command(tr, 0.0, mean.data(), sd.data()), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_NE(std::string(tandem_last_error()).find("no belief yet"), std::string::npos);
  EXPECT_EQ(tandem_tracker_predict(tr, 1.0, nullptr), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(tandem_tracker_belief(tr, nullptr, nullptr, nullptr, nullptr, nullptr), TANDEM_E_INVALID_ARGUMENT);
  tandem_tracker_destroy(tr);

  tr = make(4);
  Eigen::VectorXd m(D), m2(D);
  ASSERT_EQ(tandem_tracker_belief(tr, nullptr, nullptr, nullptr, m.data(), nullptr), TANDEM_OK);
  Eigen::VectorXd pi = pose(4);
  RowMajor bad = Sp;
  tandem_step_info info{};
  info.status = -99;
  pi(1) = std::nan("");
  EXPECT_EQ(tandem_tracker_observe(tr, period * 4, pi.data(), Sp.data(), &info), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_NE(std::string(tandem_last_error()).find("NaN"), std::string::npos);
  pi = pose(4);
  bad(0, 0) = -1e-3;  // not PSD
  EXPECT_EQ(tandem_tracker_observe(tr, period * 4, pi.data(), bad.data(), &info), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_NE(std::string(tandem_last_error()).find("positive semi-definite"), std::string::npos);
  bad = Sp;
  bad(0, 1) = 1e-7;  // not symmetric
  EXPECT_EQ(tandem_tracker_update(tr, pi.data(), bad.data(), &info), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(tandem_tracker_observe(tr, -5.0, pi.data(), Sp.data(), &info), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(tandem_tracker_observe(tr, std::numeric_limits<double>::infinity(), pi.data(), Sp.data(), &info),
            TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(tandem_tracker_observe(tr, period * 4, nullptr, Sp.data(), &info), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(tandem_tracker_command(tr, std::nan(""), mean.data(), sd.data()), TANDEM_E_INVALID_ARGUMENT);
  // A clock that jumped by a day: refused at once, not 1.7 million predictions.
  const double far = period * (3 + TANDEM_MAX_GAP_STEPS + 1);  // one step past the longest gap
  EXPECT_EQ(tandem_tracker_observe(tr, 86400.0, pi.data(), Sp.data(), &info), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_NE(std::string(tandem_last_error()).find("TANDEM_MAX_GAP_STEPS"), std::string::npos);
  EXPECT_EQ(tandem_tracker_observe(tr, far, pi.data(), Sp.data(), &info), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(tandem_tracker_predict(tr, far, &info), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(tandem_tracker_command(tr, far, mean.data(), sd.data()), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(tandem_tracker_set_gate(tr, 0.7, 0.3), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(tandem_tracker_set_gate(tr, 1e-4, -1.0), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_NE(std::string(tandem_last_error()).find("tandem_tracker_set_gate: innovation gate: the re-acquisition time"),
            std::string::npos)
      << tandem_last_error();
  EXPECT_EQ(tandem_tracker_set_gate(tr, std::nan(""), 0.3), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(info.status, -99);  // never written on an invalid argument
  EXPECT_EQ(mean[0], -7.0);
  long step = -1;
  ASSERT_EQ(tandem_tracker_belief(tr, &step, nullptr, nullptr, m2.data(), nullptr), TANDEM_OK);
  EXPECT_EQ(step, 3);
  EXPECT_EQ(std::memcmp(m.data(), m2.data(), sizeof(double) * static_cast<size_t>(D)), 0);
  tandem_tracker_counts n{};
  ASSERT_EQ(tandem_tracker_counts_get(tr, &n), TANDEM_OK);
  EXPECT_EQ(n.updates + n.gated, 3);
  EXPECT_EQ(n.stale + n.failures, 0);
  // restart: the next observation starts again at the task's initial belief, at its own time.
  ASSERT_EQ(tandem_tracker_restart(tr), TANDEM_OK);
  ASSERT_EQ(tandem_tracker_observe(tr, 100.0, pi.data(), Sp.data(), &info), TANDEM_OK);
  EXPECT_EQ(info.started, 1);
  double t = 0.0;
  ASSERT_EQ(tandem_tracker_belief(tr, &step, &t, nullptr, m2.data(), nullptr), TANDEM_OK);
  EXPECT_EQ(step, 0);
  EXPECT_EQ(t, 100.0);
  for (int d = 0; d < D; ++d) EXPECT_EQ(m2(d), bundle.tasks[0].initial_mean(d));
  tandem_tracker_destroy(tr);
  tandem_tracker_destroy(nullptr);
  // The longest gap itself is predicted across.
  tr = make(4);
  ASSERT_EQ(tandem_tracker_predict(tr, period * (3 + TANDEM_MAX_GAP_STEPS), &info), TANDEM_OK) << tandem_last_error();
  EXPECT_EQ(info.step, 3 + TANDEM_MAX_GAP_STEPS);
  tandem_tracker_destroy(tr);
}

// Re-acquisition on the caller's clock: with the gate set to re-open 2.5 periods after the last
// accepted pose, a person who really moved 5 m is gated twice, then taken (S inflated), and it
// is counted.
TEST_F(CApiTracker, GateAndReacquisitionOnTheCallersClock) {
  tandem_tracker* tr = make(6);
  ASSERT_EQ(tandem_tracker_set_gate(tr, 1e-4, 2.5 * period), TANDEM_OK);
  Eigen::VectorXd pi;
  tandem_step_info info{};
  int first_taken = -1;
  for (int k = 6; k < 12 && first_taken < 0; ++k) {
    pi = pose(k);
    pi(0) += 5.0;  // the person is 5 m away now
    const int st = tandem_tracker_observe(tr, period * k, pi.data(), Sp.data(), &info);
    if (st == TANDEM_OK) {
      first_taken = k;
    } else {
      EXPECT_EQ(st, TANDEM_GATED);
    }
  }
  // The last accepted pose was step 5: 6 and 7 (1 and 2 periods after it) are gated, 8 (3 > 2.5
  // periods) re-acquires.
  EXPECT_EQ(first_taken, 8);
  EXPECT_GT(info.inflation, 1.0);
  tandem_tracker_counts n{};
  ASSERT_EQ(tandem_tracker_counts_get(tr, &n), TANDEM_OK);
  EXPECT_EQ(n.gated, 2);
  EXPECT_EQ(n.reacquisitions, 1);
  // The gate off: everything is taken.
  ASSERT_EQ(tandem_tracker_set_gate(tr, 0.0, 0.0), TANDEM_OK);
  pi(0) -= 10.0;
  EXPECT_EQ(tandem_tracker_observe(tr, period * 10, pi.data(), Sp.data(), &info), TANDEM_OK);
  EXPECT_TRUE(std::isinf(info.gate_threshold));
  tandem_tracker_destroy(tr);
}

// tandem_filter_create_ex with the model's own per-output targets gives the model's filter.
TEST_F(CApiTracker, MixedTargetFilterEqualsTheModelsFilter) {
  const tandem::filter::GpAdfModel& fm = *bundle.tasks[0].filter;
  auto gp_of = [](const tandem::gp::GpModel& g) {
    const RowMajor X = g.inputs(), Y = g.targets(), ell = g.hyper().log_ell;
    tandem_gp* h = nullptr;
    EXPECT_EQ(tandem_gp_create(static_cast<int>(X.rows()), static_cast<int>(X.cols()), static_cast<int>(Y.cols()),
                               X.data(), Y.data(), g.mean().data(), ell.data(), g.hyper().log_sf.data(),
                               g.hyper().log_sn.data(), &h),
              TANDEM_OK)
        << tandem_last_error();
    return h;
  };
  tandem_gp *f = gp_of(fm.f()), *h = gp_of(fm.h());
  std::vector<int> targets;
  for (const auto t : fm.targets())
    targets.push_back(t == tandem::filter::Targets::delta      ? TANDEM_TARGET_DELTA
                      : t == tandem::filter::Targets::absolute ? TANDEM_TARGET_ABSOLUTE
                                                               : TANDEM_TARGET_ADVANCE);
  tandem_filter* mine = nullptr;
  ASSERT_EQ(tandem_filter_create_ex(f, h, targets.data(), fm.advanced_inputs() ? 1 : 0, &mine), TANDEM_OK)
      << tandem_last_error();
  tandem_filter* theirs = nullptr;
  ASSERT_EQ(tandem_model_filter(model, nullptr, &theirs), TANDEM_OK);
  ASSERT_EQ(tandem_filter_set_gate(mine, 0.0, 0), TANDEM_OK);
  ASSERT_EQ(tandem_filter_set_gate(theirs, 0.0, 0), TANDEM_OK);
  const RowMajor P0 = bundle.tasks[0].initial_cov;
  ASSERT_EQ(tandem_filter_reset(mine, bundle.tasks[0].initial_mean.data(), P0.data()), TANDEM_OK);
  Eigen::VectorXd a(D), b(D);
  RowMajor Pa(D, D), Pb(D, D);
  for (int k = 1; k < 8; ++k) {
    const Eigen::VectorXd pi = pose(k);
    ASSERT_EQ(tandem_filter_step(mine, pi.data(), Sp.data(), a.data(), Pa.data()), TANDEM_OK) << tandem_last_error();
    ASSERT_EQ(tandem_filter_step(theirs, pi.data(), Sp.data(), b.data(), Pb.data()), TANDEM_OK);
    EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<size_t>(D)), 0) << "step " << k;
  }
  targets[0] = 9;
  tandem_filter* bad = reinterpret_cast<tandem_filter*>(1);
  EXPECT_EQ(tandem_filter_create_ex(f, h, targets.data(), 0, &bad), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(bad, nullptr);
  EXPECT_NE(std::string(tandem_last_error()).find("targets[0] = 9"), std::string::npos);
  tandem_filter_destroy(mine);
  tandem_filter_destroy(theirs);
  tandem_gp_destroy(f);
  tandem_gp_destroy(h);
}

// The online recognizer, fed a stream one observation at a time, ends where the C++
// recognizer's whole-stream run does (and tandem_model_recognize), bit for bit; reset starts over.
TEST(CApiRecognizer, OnlineEqualsTheWholeStream) {
  tandem::test::CApiRecognizerModel fx("rec.json");
  ASSERT_TRUE(fx.recognizer);
  ASSERT_NE(fx.model, nullptr) << tandem_last_error();
  const tandem::recognise::TaskRecognizer& rec = *fx.recognizer;
  const tandem::io::Manifest& man = fx.manifest;
  tandem_recognizer* r = nullptr;
  ASSERT_EQ(tandem_recognizer_create(fx.model, &r), TANDEM_OK) << tandem_last_error();
  tandem_model_destroy(fx.model);  // the recognizer outlives the model handle
  fx.model = nullptr;
  int decided = 0;
  for (int t = 0; t < 2; ++t)
    for (const auto& d : tandem::io::load_task(man, t).human) {
      ASSERT_EQ(tandem_recognizer_reset(r), TANDEM_OK);
      const Eigen::MatrixXd Y = d.position;
      const tandem::recognise::RecognizerWorkspace ws = tandem::recognise::recognise_stream(rec, Y);
      double probs[2] = {0, 0}, progress = -1;
      int decision = -5;
      for (Eigen::Index k = 0; k < Y.rows(); ++k) {
        const Eigen::VectorXd y = Y.row(k).transpose();
        ASSERT_EQ(tandem_recognizer_observe(r, y.data(), probs, &progress, &decision), TANDEM_OK);
      }
      for (int c = 0; c < 2; ++c) EXPECT_TRUE(same_bits(probs[c], ws.probability(c)));
      EXPECT_EQ(progress, ws.tracker.progress(rec.window()));
      EXPECT_EQ(decision, ws.decision);
      decided += decision == t;
    }
  EXPECT_GE(decided, 15);  // all but handover_mid_02 (its later window's call: docs/recognition.md)
  const double nan3[3] = {0.0, std::nan(""), 0.0};
  int decision = -5;
  EXPECT_EQ(tandem_recognizer_observe(r, nan3, nullptr, nullptr, &decision), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(decision, -5);
  tandem_recognizer_destroy(r);
  tandem_recognizer_destroy(nullptr);

  // A one-task model has no recognizer.
  tandem::model::Bundle one = tandem::test::small_bundle();
  one.tasks.resize(1);
  tandem::test::TempFile g("one.json", "");
  tandem::model::save_bundle(one, g.path());
  tandem_model* model = nullptr;
  ASSERT_EQ(tandem_model_load(g.path().c_str(), &model), TANDEM_OK);
  tandem_recognizer* none = reinterpret_cast<tandem_recognizer*>(1);
  EXPECT_EQ(tandem_recognizer_create(model, &none), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(none, nullptr);
  tandem_model_destroy(model);
}
