// Learning-stage benchmarks: GPMP fit (40 demonstrations × 100 samples, one DoF) and SE-ARD
// hyper-parameter training for N = 100, 200, 400 at D = 7. Seeded synthetic data.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "tandem/gp/gp_training.hpp"
#include "tandem/learn/gpmp.hpp"

namespace {

std::vector<tandem::io::Demonstration> demos(int R, int T) {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<tandem::io::Demonstration> out;
  for (int r = 0; r < R; ++r) {
    tandem::io::Demonstration d;
    d.dofs = {"q"};
    const double dur = 1.0 + 0.2 * n(rng), amp = 1.0 + 0.1 * n(rng);
    d.time = Eigen::VectorXd::LinSpaced(T, 0.0, dur);
    d.position = (amp * (2 * M_PI * d.time.array() / dur).sin()).matrix();
    d.velocity = (amp * 2 * M_PI / dur * (2 * M_PI * d.time.array() / dur).cos()).matrix();
    out.push_back(std::move(d));
  }
  return out;
}

void BM_GpmpFit40x100(benchmark::State& state) {
  const auto d = demos(40, 100);
  for (auto _ : state) benchmark::DoNotOptimize(tandem::learn::MovementPrimitive::fit(d));
}
BENCHMARK(BM_GpmpFit40x100)->Unit(benchmark::kMillisecond);

void BM_GpTrainD7(benchmark::State& state) {
  const int N = static_cast<int>(state.range(0));
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::MatrixXd X(N, 7), Y(N, 1);
  for (int i = 0; i < N; ++i) {
    for (int d = 0; d < 7; ++d) X(i, d) = n(rng);
    Y(i, 0) = std::sin(X(i, 0)) + 0.5 * X(i, 1) * X(i, 2) + 0.05 * n(rng);
  }
  const tandem::gp::GpTrainOptions opt;  // defaults: 3 starts, <= 200 L-BFGS iterations each
  tandem::gp::GpTrainReport report;
  for (auto _ : state) benchmark::DoNotOptimize(tandem::gp::train_gp(X, Y, opt, &report));
  state.counters["nlml_evals"] = report.evaluations.at(0);
  state.SetLabel("1 output, default options (3 starts)");
}
BENCHMARK(BM_GpTrainD7)->Arg(100)->Arg(200)->Arg(400)->Unit(benchmark::kMillisecond);

}  // namespace
