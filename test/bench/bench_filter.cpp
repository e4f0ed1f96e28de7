// Filter-stage benchmarks (issue 3): predict (MM of f at the belief), update (MM of h at the
// predicted belief plus the Kalman algebra, timed as step − predict is not separable, so the
// MM of h alone is reported) and the full step, at (D, F, N) ∈ {(3,3,200), (7,3,50), (7,3,100),
// (7,3,200), (7,3,400), (14,3,100)}, with 1 and 2 threads; and issue 19's two-arm model, exact and
// with shared length-scales (BM_StepTwoArms).
// Random models: test/bench/bench_models.hpp. p99 / max per call: tandem_filter_latency.
#include <benchmark/benchmark.h>

#include "bench_models.hpp"
#include "tandem/filter/gp_adf.hpp"

namespace {

using namespace tandem;

// Whole steps of case c, the belief reset every 100 steps.
void run_steps(benchmark::State& state, const bench::FilterCase& c, int threads) {
  filter::GpAdfWorkspace ws(*c.model, threads);
  Eigen::VectorXd m = c.m0;
  Eigen::MatrixXd P = c.P0;
  long k = 0;
  for (auto _ : state) {
    if (k % 100 == 0) m = c.m0, P = c.P0;
    auto r = filter::step(*c.model, ws, m, P, c.pis.col(k % 16), c.Spi);
    benchmark::DoNotOptimize(r);
    ++k;
  }
}

void BM_Step(benchmark::State& state) {
  run_steps(state, bench::make_case(int(state.range(0)), int(state.range(1)), int(state.range(2))), int(state.range(3)));
}

void BM_Predict(benchmark::State& state) {
  const auto c = bench::make_case(int(state.range(0)), int(state.range(1)), int(state.range(2)));
  filter::GpAdfWorkspace ws(*c.model, int(state.range(3)));
  for (auto _ : state) {
    auto st = filter::predict(*c.model, ws, c.m0, c.P0, ws.mp, ws.Pp);
    benchmark::DoNotOptimize(st);
  }
}

void BM_Update(benchmark::State& state) {  // MM of h at the predicted belief
  const auto c = bench::make_case(int(state.range(0)), int(state.range(1)), int(state.range(2)));
  filter::GpAdfWorkspace ws(*c.model, int(state.range(3)));
  filter::predict(*c.model, ws, c.m0, c.P0, ws.mp, ws.Pp);
  for (auto _ : state) {
    auto st = filter::moments(c.model->h(), ws.wh, ws.mp, ws.Pp, true, ws.mh, ws.Sh, ws.Cxh);
    benchmark::DoNotOptimize(st);
  }
}

// Issue 19's two-arm model: 14 joints plus phase, rate and one style coordinate (D = 17, the
// last three outputs of f static as in a trained model), F = 3, N = 200, exact (per-output
// length-scales) and with shared length-scales, one thread.
void BM_StepTwoArms(benchmark::State& state) {
  run_steps(state, bench::make_case(17, 3, 200, 1, state.range(0) != 0, 3), 1);
}
BENCHMARK(BM_StepTwoArms)->ArgName("shared")->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

void sizes(benchmark::internal::Benchmark* b) {
  b->ArgNames({"D", "F", "N", "threads"});
  for (int t : {1, 2})
    for (auto dfn : {std::array<int, 3>{3, 3, 200}, {7, 3, 50}, {7, 3, 100}, {7, 3, 200}, {7, 3, 400}, {14, 3, 100}})
      b->Args({dfn[0], dfn[1], dfn[2], t});
  b->Unit(benchmark::kMicrosecond);
}

BENCHMARK(BM_Predict)->Apply(sizes);
BENCHMARK(BM_Update)->Apply(sizes);
BENCHMARK(BM_Step)->Apply(sizes);

}  // namespace
