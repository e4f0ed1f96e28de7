// The real-time path allocates nothing (STYLE.md practice 2, build-notes §7.2), counted by the
// replaced allocation functions of test/alloc_counter.hpp (this thread, or every thread).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <limits>
#include <vector>

#include "alloc_counter.hpp"
#include "filter/gp_reference.hpp"
#include "tandem/filter/correction_smoother.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/filter/tracker.hpp"
#include "tandem/filter/moment_matching.hpp"

using tandem::test::CountAllScope;
using tandem::test::CountScope;
namespace {
void* volatile& sink = tandem::test::alloc_sink;
}  // namespace

TEST(AllocationCounter, SeesEveryKindOfAllocation) {
  std::size_t n_malloc = 0, n_new = 0, n_eigen = 0, n_vector = 0, n_aligned = 0;
  {
    CountScope c;
    void* p = std::malloc(64);
    sink = p;
    std::free(p);
    n_malloc = c.count();
  }
  {
    CountScope c;
    int* p = new int(3);
    sink = p;
    delete p;
    n_new = c.count();
  }
  {
    CountScope c;
    Eigen::MatrixXd m(10, 10);
    sink = m.data();
    n_eigen = c.count();
  }
  {
    CountScope c;
    std::vector<double> v;
    v.push_back(1.0);
    sink = v.data();
    n_vector = c.count();
  }
  {
    CountScope c;
    void* p = std::aligned_alloc(64, 128);
    sink = p;
    std::free(p);
    n_aligned = c.count();
  }
  // An allocation inside libtandem (GpModel::predict builds a k_* temporary) is seen too.
  const auto g = tandem::test::make_gp(10, 2, 1, 9);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(2), mean(1), var(1);
  std::size_t n_library = 0;
  {
    CountScope c;
    g.predict(x, mean, var);
    n_library = c.count();
  }
  EXPECT_GE(n_library, 1u);
  EXPECT_EQ(n_malloc, 1u);
  EXPECT_EQ(n_new, 1u);
  EXPECT_GE(n_eigen, 1u);
  EXPECT_GE(n_vector, 1u);
  EXPECT_EQ(n_aligned, 1u);
}

namespace {

// 10⁴ calls of moments() over a cycle of input means; returns the allocations counted.
std::size_t count_moment_allocations(const tandem::gp::GpModel& g, bool shared_geometry, bool with_noise) {
  using namespace tandem::filter;
  std::mt19937_64 rng(5);
  const Eigen::MatrixXd mus = 0.5 * tandem::test::randn(g.d(), 16, rng);
  const Eigen::MatrixXd S = tandem::test::random_cov(g.d(), 0.5, rng);
  MomentWorkspace ws(g);
  ws.use_shared_geometry = shared_geometry;
  Eigen::VectorXd M(g.e());
  Eigen::MatrixXd V(g.e(), g.e()), C(g.d(), g.e());
  EXPECT_TRUE(moments(g, ws, mus.col(0), S, with_noise, M, V, C).ok());  // warm-up
  int not_ok = 0;
  std::size_t n = 0;
  {
    CountScope c;
    for (int k = 0; k < 10000; ++k)
      if (!moments(g, ws, mus.col(k % 16), S, with_noise, M, V, C).ok()) ++not_ok;
    n = c.count();
  }
  EXPECT_EQ(not_ok, 0);
  EXPECT_TRUE(M.allFinite() && V.allFinite() && C.allFinite());
  return n;
}

}  // namespace

TEST(NoAllocation, MomentsGeneralPath) {
  const auto g = tandem::test::make_gp(40, 7, 3, 1);
  EXPECT_EQ(count_moment_allocations(g, false, true), 0u);
}

TEST(NoAllocation, MomentsSharedLengthScales) {
  const auto g = tandem::test::make_gp(40, 7, 3, 2, /*shared=*/true);
  ASSERT_TRUE(g.shared_length_scales());
  EXPECT_EQ(count_moment_allocations(g, true, false), 0u);
}

TEST(NoAllocation, MomentsScalarInputAndOutput) {
  const auto g = tandem::test::make_gp(20, 1, 1, 3);
  EXPECT_EQ(count_moment_allocations(g, true, true), 0u);
}

// 10⁴ filter steps (D = 7, F = 3, delta targets), 10³ five-step look-aheads and 2·10³ split steps
// (predict, then update): no allocation, with and without the worker thread (whose allocations
// the process-wide counter sees).
void step_and_lookahead_allocate_nothing(int threads) {
  using namespace tandem::filter;
  const int D = 7, F = 3;
  auto f = std::make_shared<const tandem::gp::GpModel>(tandem::test::make_gp(30, D, D, 11));
  auto h = std::make_shared<const tandem::gp::GpModel>(tandem::test::make_gp(30, D, F, 12));
  const GpAdfModel model(f, h);
  GpAdfWorkspace ws(model, threads);
  std::mt19937_64 rng(13);
  const Eigen::MatrixXd obs = 0.5 * tandem::test::randn(F, 16, rng);
  const Eigen::MatrixXd Spi = tandem::test::random_cov(F, 0.2, rng);
  const Eigen::VectorXd m0 = 0.2 * tandem::test::randn(D, 1, rng);
  const Eigen::MatrixXd P0 = tandem::test::random_cov(D, 0.3, rng);
  Eigen::VectorXd m = m0;
  Eigen::MatrixXd P = P0;
  Eigen::MatrixXd means(D, 5), covs(D, 5 * D);
  EXPECT_TRUE(step(model, ws, m, P, obs.col(0), Spi).ok());  // warm-up
  EXPECT_TRUE(lookahead(model, ws, m, P, means, covs).ok());
  int not_ok = 0;
  std::size_t n_step = 0, n_look = 0, n_all = 0;
  {
    CountAllScope all;
    CountScope c;
    for (int k = 0; k < 10000; ++k) {
      if (k % 100 == 0) {  // restart from the prior now and then so the belief stays varied
        m = m0;
        P = P0;
      }
      if (!step(model, ws, m, P, obs.col(k % 16), Spi).ok()) ++not_ok;
    }
    n_step = c.count();
    n_all = all.count();
  }
  {
    CountScope c;
    for (int k = 0; k < 1000; ++k)
      if (!lookahead(model, ws, m, P, means, covs).ok()) ++not_ok;
    n_look = c.count();
  }
  // The split step as tandemd runs it: predict into the caller's buffers, update from them.
  Eigen::VectorXd mp(D);
  Eigen::MatrixXd Pp(D, D);
  std::size_t n_split = 0;
  {
    CountAllScope all;
    for (int k = 0; k < 2000; ++k) {
      if (k % 100 == 0) {
        m = m0;
        P = P0;
      }
      if (!predict(model, ws, m, P, mp, Pp).ok() || !update(model, ws, mp, Pp, obs.col(k % 16), Spi, m, P).ok())
        ++not_ok;
    }
    n_split = all.count();
  }
  EXPECT_EQ(n_split, 0u);
  EXPECT_EQ(not_ok, 0);
  EXPECT_EQ(n_step, 0u);
  EXPECT_EQ(n_look, 0u);
  EXPECT_EQ(n_all, 0u);
  EXPECT_TRUE(m.allFinite() && P.allFinite() && means.allFinite() && covs.allFinite());
}

TEST(NoAllocation, GpAdfStepAndLookahead) { step_and_lookahead_allocate_nothing(1); }
TEST(NoAllocation, GpAdfStepAndLookaheadWorkerThread) { step_and_lookahead_allocate_nothing(2); }

// The process-wide counter sees an allocation made on another thread.
// The progressive update (several sub-updates, each re-doing the moments of h) through the
// model's setting (step) and explicitly (update_progressive).
void progressive_update_allocates_nothing() {
  using namespace tandem::filter;
  const int D = 7, F = 3;
  auto f = std::make_shared<const tandem::gp::GpModel>(tandem::test::make_gp(30, D, D, 21));
  auto h = std::make_shared<const tandem::gp::GpModel>(tandem::test::make_gp(30, D, F, 22));
  GpAdfModel model(f, h);
  model.set_progressive(ProgressiveUpdate{4, 0.5});
  GpAdfWorkspace ws(model);
  std::mt19937_64 rng(23);
  const Eigen::MatrixXd obs = 0.5 * tandem::test::randn(F, 16, rng);
  const Eigen::MatrixXd Spi = tandem::test::random_cov(F, 0.2, rng);
  const Eigen::VectorXd m0 = 0.2 * tandem::test::randn(D, 1, rng);
  const Eigen::MatrixXd P0 = tandem::test::random_cov(D, 0.5, rng);
  Eigen::VectorXd m = m0, mp(D);
  Eigen::MatrixXd P = P0, Pp(D, D);
  EXPECT_TRUE(step(model, ws, m, P, obs.col(0), Spi).ok());  // warm-up
  int not_ok = 0, multi = 0;
  std::size_t n_all = 0;
  {
    CountAllScope all;
    for (int k = 0; k < 2000; ++k) {
      if (k % 20 == 0) {
        m = m0;
        P = P0;
      }
      if (!step(model, ws, m, P, obs.col(k % 16), Spi).ok()) ++not_ok;
      multi += ws.sub_updates > 1;
      if (!predict(model, ws, m, P, mp, Pp).ok() ||
          !update_progressive(model, ws, mp, Pp, obs.col(k % 16), Spi, m, P, ProgressiveUpdate{3, 0.25}).ok())
        ++not_ok;
    }
    n_all = all.count();
  }
  EXPECT_EQ(n_all, 0u);
  EXPECT_EQ(not_ok, 0);
  EXPECT_GT(multi, 0);  // the sub-update path was taken
  EXPECT_TRUE(m.allFinite() && P.allFinite());
}

TEST(NoAllocation, GpAdfProgressiveUpdate) { progressive_update_allocates_nothing(); }

// The phase-slip test taken (filter::PhaseSlip: the prediction widened along state component 5,
// S factored again) and refused, 2000 updates.
TEST(NoAllocation, GpAdfUpdateWithPhaseSlip) {
  using namespace tandem::filter;
  const int D = 7, F = 3, s = 5;
  auto f = std::make_shared<const tandem::gp::GpModel>(tandem::test::make_gp(30, D, D, 41));
  auto h = std::make_shared<const tandem::gp::GpModel>(tandem::test::make_gp(30, D, F, 42));
  const GpAdfModel model(f, h);
  GpAdfWorkspace ws(model);
  std::mt19937_64 rng(43);
  const Eigen::VectorXd m = 0.2 * tandem::test::randn(D, 1, rng);
  const Eigen::MatrixXd P = tandem::test::random_cov(D, 0.3, rng);
  const Eigen::MatrixXd Spi = 1e-4 * Eigen::MatrixXd::Identity(F, F);
  Eigen::VectorXd mo(D);
  Eigen::MatrixXd Po(D, D);
  // An observation along the predicted observation's slope on component s, and one off it.
  ASSERT_TRUE(update(model, ws, m, P, Eigen::VectorXd::Zero(F), Spi, mo, Po).ok());
  const Eigen::VectorXd b = ws.Cxh.row(s).transpose() / P(s, s);
  const Eigen::VectorXd along = ws.mh + 0.5 * b;
  Eigen::VectorXd off = ws.mh;
  off(0) += 10.0 * std::sqrt(ws.S(0, 0));
  const StepResult probe = update(model, ws, m, P, along, Spi, mo, Po);
  ASSERT_TRUE(probe.ok());
  const double gate = probe.nis / 2.0;
  const PhaseSlip slip{s, 1e-3, 1.0};
  int slips = 0, gated = 0;
  std::size_t n = 0;
  {
    CountAllScope all;
    for (int k = 0; k < 2000; ++k) {
      const StepResult r = update(model, ws, m, P, k % 2 ? off : along, Spi, mo, Po, gate,
                                  std::numeric_limits<double>::infinity(), slip);
      slips += r.phase_slip;
      gated += r.code == StepCode::gated;
    }
    n = all.count();
  }
  EXPECT_EQ(n, 0u);
  EXPECT_EQ(slips, 1000);
  EXPECT_EQ(gated, 1000);
  EXPECT_TRUE(mo.allFinite() && Po.allFinite());
}

TEST(AllocationCounter, SeesAnotherThreadsAllocation) {
  tandem::filter::WorkerThread w;
  std::size_t n = 0;
  {
    CountAllScope all;
    w.post([](void*) { sink = new int(4); }, nullptr);
    w.wait();
    n = all.count();
  }
  delete static_cast<int*>(sink);
  EXPECT_GE(n, 1u);
}

// ---- recognise: the online task recognizer (observe, reset) allocates nothing ----------------
#include "tandem/recognise/task_recognizer.hpp"

TEST(NoAllocation, TaskRecognizerObserve) {
  using namespace tandem::recognise;
  // Two tasks in 2-D: move along x, or along y (slightly bent), 6 demonstrations each.
  std::vector<TaskData> tasks{{"x", {}}, {"y", {}}};
  for (int c = 0; c < 2; ++c)
    for (int r = 0; r < 6; ++r) {
      const int T = 50 + 7 * r;
      tandem::io::Demonstration d;
      d.time = Eigen::VectorXd::LinSpaced(T, 0.0, 0.01 * (T - 1));
      d.position.resize(T, 2);
      for (int k = 0; k < T; ++k) {
        const double s = static_cast<double>(k) / (T - 1), bend = 0.05 * (r - 2.5) * s * s;
        d.position.row(k) = c == 0 ? Eigen::RowVector2d(s, bend) : Eigen::RowVector2d(bend, s);
      }
      d.velocity = Eigen::MatrixXd::Zero(T, 2);
      tasks[static_cast<size_t>(c)].demos.push_back(d);
    }
  RecognizerOptions with_later;
  with_later.later_offset = 0.5;  // and a second window (RecognizerOptions::later_offset)
  for (const RecognizerOptions& o : {RecognizerOptions{}, with_later}) {
    const TaskRecognizer model = train_task_recognizer(tasks, o);
    ASSERT_EQ(model.has_later(), o.later_offset > 0.0);
    RecognizerWorkspace ws(model);
    Eigen::VectorXd y(2);
    std::size_t n = 0;
    int decided = 0;
    {
      CountScope c;
      for (int rep = 0; rep < 20; ++rep) {
        ws.reset();
        for (int k = 0; k < 80; ++k) {
          const double s = k / 60.0;
          y << (rep % 2 ? 0.0 : s), (rep % 2 ? s : 0.0);
          observe(model, ws, y);
        }
        y(0) = std::nan("");
        observe(model, ws, y);  // rejected, still no allocation
        decided += ws.decision == rep % 2;
      }
      n = c.count();
    }
    EXPECT_EQ(n, 0u);
    EXPECT_EQ(decided, 20);
  }
}

namespace {

// filter::Tracker (the one belief holder of the daemon, predict, the evaluation and the C API):
// 5000 steps mixing updates (prepared and not), dropouts, look-ahead commands, in-place
// observations of a looked-ahead step, stale observations, holds and resets.
void tracker_allocates_nothing(int threads, bool rate_modes = false) {
  using namespace tandem::filter;
  const int D = 7, F = 3;
  auto f = std::make_shared<const tandem::gp::GpModel>(tandem::test::make_gp(30, D, D, 31));
  auto h = std::make_shared<const tandem::gp::GpModel>(tandem::test::make_gp(30, D, F, 32));
  GpAdfModel model(f, h);
  if (rate_modes) model.set_rate_modes(RateModes::two(5, 0.01, 0.05, 0.2));  // the IMM's buffers too
  // The jump test on: a limit the clean observations pass and the glitch does not.
  model.set_observation_step_limit(Eigen::VectorXd::Constant(F, 10.0));
  // The gate on (never re-opening) with a small false-alarm rate: the clean observations pass,
  // the glitch of the default case is gated.
  Tracker tr(model, threads, InnovationGate{1e-12, 0});
  CorrectionSmoother smoother(4, 0.5);
  std::mt19937_64 rng(33);
  const Eigen::MatrixXd obs = 0.5 * tandem::test::randn(F, 16, rng);
  const Eigen::MatrixXd Spi = tandem::test::random_cov(F, 0.2, rng);
  const Eigen::VectorXd m0 = 0.2 * tandem::test::randn(D, 1, rng);
  const Eigen::MatrixXd P0 = tandem::test::random_cov(D, 0.3, rng);
  Eigen::VectorXd mean(4), sd(4), before(4), glitch(F);
  tr.reset(m0, P0);
  EXPECT_TRUE(tr.update(obs.col(0), Spi).ok());  // warm-up
  int not_ok = 0, stale = 0, gated = 0;
  std::size_t n = 0;
  {
    CountAllScope all;
    for (int k = 0; k < 5000; ++k) {
      if (k % 100 == 0) tr.reset(m0, P0, 0);
      const auto pi = obs.col(k % 16);
      switch (k % 5) {
        case 0:
          tr.prepare();
          before = tr.prediction_mean().head(4);
          if (!tr.update(pi, Spi).ok()) ++not_ok;
          smoother.correct(before, tr.mean().head(4));
          break;
        case 1:
          if (!tr.predict_to(tr.step() + 1).ok()) ++not_ok;
          smoother.decay();
          break;
        case 2:
          if (!tr.command(tr.step() + 2, mean, sd).ok()) ++not_ok;
          if (!tr.observe(tr.step(), pi, Spi).ok()) ++not_ok;  // the looked-ahead step
          break;
        case 3:
          if (tr.observe(tr.step(), pi, Spi).code == StepCode::stale_step) ++stale;
          if (!tr.observe(tr.step() + 3, pi, Spi).ok()) ++not_ok;
          break;
        default:
          tr.hold(0.4, mean);
          sd.setConstant(0.1);
          smoother.apply(0.4, mean, sd);
          glitch = pi.array() + 1e3;  // a glitch (the buffer sized before the scope)
          if (tr.update(glitch, Spi).code == StepCode::gated) ++gated;
          break;
      }
    }
    n = all.count();
  }
  EXPECT_EQ(n, 0u);
  EXPECT_EQ(not_ok, 0);
  EXPECT_EQ(stale, 1000);
  EXPECT_EQ(gated, 1000);
  EXPECT_EQ(tr.jumps(), 1000);  // each glitch jumps from the observation before it
  EXPECT_TRUE(tr.mean().allFinite() && tr.cov().allFinite() && mean.allFinite());
}

}  // namespace

TEST(NoAllocation, TrackerEveryOperation) { tracker_allocates_nothing(1); }
TEST(NoAllocation, TrackerEveryOperationWorkerThread) { tracker_allocates_nothing(2); }
TEST(NoAllocation, TrackerWithRateModesEveryOperation) { tracker_allocates_nothing(1, true); }
