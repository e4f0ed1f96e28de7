// The two-thread hand-over of moment matching: the caller never waits for a worker that does
// not run (revoked jobs) or that holds a pair and stops inside it (the caller completes that
// pair itself), and the results stay bit-identical to one thread. The worker is blocked on
// purpose, indefinitely, until the test releases it: a caller that waited would hang the test
// (no timing is asserted).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <atomic>
#include <memory>
#include <thread>

#include "filter/gp_reference.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/filter/moment_matching.hpp"
#include "tandem/filter/worker_thread.hpp"

using namespace tandem::filter;

namespace {

// A gate a job or a hook blocks on until the test opens it.
struct Gate {
  std::atomic<int> entered{0};
  std::atomic<bool> open{false};
  static void block(void* p) {  // every entry blocks until open
    auto* g = static_cast<Gate*>(p);
    g->entered.fetch_add(1);
    while (!g->open.load()) std::this_thread::yield();
  }
  static void block_first(void* p) {  // only the first entry blocks
    auto* g = static_cast<Gate*>(p);
    if (g->entered.fetch_add(1) == 0)
      while (!g->open.load()) std::this_thread::yield();
  }
  void wait_entered() const {
    while (entered.load() == 0) std::this_thread::yield();
  }
};

struct Counter {
  std::atomic<int> runs{0};
  static void run(void* p) { static_cast<Counter*>(p)->runs.fetch_add(1); }
};

struct Case {
  std::shared_ptr<const tandem::gp::GpModel> f, h;
  std::unique_ptr<GpAdfModel> model;
  Eigen::MatrixXd obs, Spi, P0;
  Eigen::VectorXd m0;
  explicit Case(std::uint64_t seed) {
    const int D = 7, F = 3;
    f = std::make_shared<const tandem::gp::GpModel>(tandem::test::make_gp(41, D, D, seed));
    h = std::make_shared<const tandem::gp::GpModel>(tandem::test::make_gp(29, D, F, seed + 1));
    model = std::make_unique<GpAdfModel>(f, h);
    std::mt19937_64 rng(seed + 2);
    obs = 0.5 * tandem::test::randn(F, 16, rng);
    Spi = tandem::test::random_cov(F, 0.2, rng);
    m0 = 0.2 * tandem::test::randn(D, 1, rng);
    P0 = tandem::test::random_cov(D, 0.3, rng);
  }
};

// One step in the reference (one thread) and in `ws` from the same belief: bit-identical.
void expect_same_step(const Case& c, GpAdfWorkspace& ref, GpAdfWorkspace& ws, Eigen::VectorXd& m_ref, Eigen::MatrixXd& P_ref,
                      Eigen::VectorXd& m, Eigen::MatrixXd& P, int k) {
  const StepResult r0 = step(*c.model, ref, m_ref, P_ref, c.obs.col(k % 16), c.Spi);
  const StepResult r1 = step(*c.model, ws, m, P, c.obs.col(k % 16), c.Spi);
  ASSERT_TRUE(r0.ok() && r1.ok());
  EXPECT_TRUE(m == m_ref && P == P_ref) << "step " << k << "\n" << (m - m_ref).transpose() << "\n" << P - P_ref;
  EXPECT_EQ(r0.log_likelihood, r1.log_likelihood);
}

void run_moments(const tandem::gp::GpModel& g, MomentWorkspace& ws, const Eigen::VectorXd& mu, const Eigen::MatrixXd& S,
                 Eigen::VectorXd& M, Eigen::MatrixXd& V, Eigen::MatrixXd& C) {
  M.resize(g.e());
  V.resize(g.e(), g.e());
  C.resize(g.d(), g.e());
  ASSERT_TRUE(moments(g, ws, mu, S, true, M, V, C).ok());
}

}  // namespace

// With a worker the output pairs are split between two threads, each pair computed by the same
// code from the same inputs into its own slot: M, V and C are bit-identical to one thread, on the
// general path (f-sized and h-sized GPs) and with shared length-scales (where the worker is not
// used at all).
TEST(WorkerThreadHandover, MomentsBitIdenticalToOneThread) {
  for (int E : {3, 7})
    for (bool shared : {false, true}) {
      const auto g = tandem::test::make_gp(37, 7, E, 31 + E, shared);  // N odd: masked tails
      std::mt19937_64 rng(32);
      const Eigen::VectorXd mu = 0.4 * tandem::test::randn(7, 1, rng);
      const Eigen::MatrixXd S = tandem::test::random_cov(7, 0.5, rng);
      WorkerThread worker;
      MomentWorkspace one(g), two(g, &worker);
      Eigen::VectorXd M1, M2;
      Eigen::MatrixXd V1, V2, C1, C2;
      run_moments(g, one, mu, S, M1, V1, C1);
      run_moments(g, two, mu, S, M2, V2, C2);
      EXPECT_TRUE(M1 == M2 && V1 == V2 && C1 == C2) << "E " << E << " shared " << shared << "\n" << V1 - V2;
    }
}

// Filter steps and a look-ahead with the worker thread equal those on one thread, bit for bit.
TEST(WorkerThreadHandover, StepsBitIdenticalToOneThread) {
  const Case c(33);
  GpAdfWorkspace one(*c.model), two(*c.model, 2);
  EXPECT_EQ(one.threads(), 1);
  EXPECT_EQ(two.threads(), 2);
  Eigen::VectorXd m_ref = c.m0, m = c.m0;
  Eigen::MatrixXd P_ref = c.P0, P = c.P0;
  for (int k = 0; k < 8; ++k) expect_same_step(c, one, two, m_ref, P_ref, m, P, k);
  const int D = 7;
  Eigen::MatrixXd means0(D, 4), covs0(D, 4 * D), means1(D, 4), covs1(D, 4 * D);
  ASSERT_TRUE(lookahead(*c.model, one, m_ref, P_ref, means0, covs0).ok());
  ASSERT_TRUE(lookahead(*c.model, two, m_ref, P_ref, means1, covs1).ok());
  EXPECT_TRUE(means0 == means1 && covs0 == covs1);
}

TEST(WorkerThread, RevokedJobNeverRunsAndLaterJobsDo) {
  WorkerThread w;
  Gate gate;
  const auto t1 = w.post(&Gate::block, &gate);
  gate.wait_entered();
  EXPECT_FALSE(w.revoke(t1));  // started
  Counter c;
  const auto t2 = w.post(&Counter::run, &c);
  EXPECT_TRUE(w.revoke(t2));  // the worker is blocked: t2 not started
  w.wait();                   // returns at once: the last job was revoked
  gate.open.store(true);
  w.wait_finished(t1);
  EXPECT_TRUE(w.finished(t1));
  const auto t3 = w.post(&Counter::run, &c);
  w.wait();
  EXPECT_TRUE(w.finished(t3));
  EXPECT_FALSE(w.revoke(t3));
  EXPECT_EQ(c.runs.load(), 1);  // t3 only: jobs run in order, so t2 would have run before t3
}

// The worker is busy with another job for the whole run of steps: every moment-matching job is
// revoked, the caller does all pairs, results are those of one thread; then it runs again.
TEST(WorkerThreadHandover, BlockedWorkerNeitherStallsNorCorruptsSteps) {
  const Case c(61);
  GpAdfWorkspace ref(*c.model), ws(*c.model, 2);
  ASSERT_NE(ws.wf.worker, nullptr);
  Gate gate;
  ws.wf.worker->post(&Gate::block, &gate);
  gate.wait_entered();
  MomentProbe pf, ph;
  ws.wf.probe = &pf;
  ws.wh.probe = &ph;
  Eigen::VectorXd m_ref = c.m0, m = c.m0;
  Eigen::MatrixXd P_ref = c.P0, P = c.P0;
  for (int k = 0; k < 6; ++k) {
    expect_same_step(c, ref, ws, m_ref, P_ref, m, P, k);
    EXPECT_TRUE(pf.revoked && ph.revoked) << "step " << k;
    EXPECT_EQ(pf.worker_units + ph.worker_units, 0);
    EXPECT_EQ(pf.caller_units, 28);
    EXPECT_EQ(ph.caller_units, 6);
  }
  gate.open.store(true);
  for (int k = 6; k < 12; ++k) expect_same_step(c, ref, ws, m_ref, P_ref, m, P, k);
  EXPECT_EQ(gate.entered.load(), 1);
}

// The worker stops inside the first pair it claims (until released): the caller completes that
// pair itself; the following calls, which the stuck worker cannot start, are revoked, and their
// inputs go to the other buffer while the stuck worker still reads its own.
TEST(WorkerThreadHandover, WorkerStuckInsideAPairNeitherStallsNorCorruptsSteps) {
  const Case c(71);
  GpAdfWorkspace ref(*c.model);
  GpAdfWorkspace ws(*c.model, 2);
  Gate gate;
  MomentProbe pf, ph;
  pf.worker_hook = &Gate::block_first;
  pf.worker_hook_ctx = &gate;
  ws.wf.probe = &pf;
  ws.wh.probe = &ph;
  Eigen::VectorXd m_ref = c.m0, m = c.m0;
  Eigen::MatrixXd P_ref = c.P0, P = c.P0;
  // Steps until the worker has claimed a pair of f (it may be too late for the first ones).
  int k = 0;
  for (; k < 2000 && gate.entered.load() == 0; ++k) {
    if (k % 50 == 0) m = m_ref = c.m0, P = P_ref = c.P0;
    expect_same_step(c, ref, ws, m_ref, P_ref, m, P, k);
  }
  if (gate.entered.load() == 0) {
    gate.open.store(true);
    GTEST_SKIP() << "the worker never claimed a pair in " << k << " steps (machine too loaded to test this)";
  }
  EXPECT_GE(pf.redundant_units, 1);  // the pair it holds, completed by the caller
  EXPECT_EQ(pf.caller_units + pf.worker_units, 28);
  for (int j = 0; j < 6; ++j, ++k) {
    expect_same_step(c, ref, ws, m_ref, P_ref, m, P, k);
    EXPECT_TRUE(pf.revoked && ph.revoked) << "step " << k;  // the worker is still stuck
  }
  gate.open.store(true);
  ws.wf.settle();
  ws.wh.settle();
  for (int j = 0; j < 6; ++j, ++k) expect_same_step(c, ref, ws, m_ref, P_ref, m, P, k);
}
