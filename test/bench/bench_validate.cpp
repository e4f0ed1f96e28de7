// Validation-stage benchmark: one validate() of a 14-joint YuMi target (both arms' forward
// kinematics with KDL, position / velocity / acceleration limits, the TCP boxes), per branch:
// a target that passes, one clamped (a joint over its position limit) and one held (NaN).
// The targets are the rest pose plus seeded small offsets, validated against a history at rest.
#include <benchmark/benchmark.h>

#include <limits>
#include <random>
#include <vector>

#include "tandem/validate/validator.hpp"

namespace {

namespace tv = tandem::validate;

enum class Branch { pass, clamp, hold };

void run(benchmark::State& state, Branch branch) {
  const tv::Validator v = tv::Validator::from_urdf_file(TANDEM_URDF);
  tv::ValidatorWorkspace ws(v);
  tv::TargetHistory h(v.dof());
  h.reset_at_rest(v.rest());
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0.0, 1e-4);  // far inside the velocity limits at 250 Hz
  std::vector<Eigen::VectorXd> targets;
  for (int k = 0; k < 64; ++k) {
    Eigen::VectorXd t = v.rest();
    for (int i = 0; i < v.dof(); ++i) t(i) += g(rng);
    if (branch == Branch::clamp) t(2) = v.upper()(2) + 1e-5;
    if (branch == Branch::hold) t(9) = std::numeric_limits<double>::quiet_NaN();
    targets.push_back(t);
  }
  const tv::Policy policy = branch == Branch::hold ? tv::Policy::hold : tv::Policy::clamp;
  std::size_t k = 0;
  for (auto _ : state) {
    const tv::ValidationResult r = tv::validate(v, ws, targets[k++ & 63u], h, policy);
    benchmark::DoNotOptimize(r);
    benchmark::DoNotOptimize(ws.output.data());
  }
  const tv::ValidationResult r = tv::validate(v, ws, targets[0], h, policy);
  const tv::Action want = branch == Branch::pass ? tv::Action::passed
                          : branch == Branch::clamp ? tv::Action::clamped
                                                    : tv::Action::held;
  if (r.action != want) state.SkipWithError("the benchmark's target did not take its branch");
  state.SetLabel("14 joints, 2 arms FK");
}

void BM_ValidatePass(benchmark::State& s) { run(s, Branch::pass); }
void BM_ValidateClamp(benchmark::State& s) { run(s, Branch::clamp); }
void BM_ValidateHold(benchmark::State& s) { run(s, Branch::hold); }
BENCHMARK(BM_ValidatePass)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ValidateClamp)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ValidateHold)->Unit(benchmark::kMicrosecond);

}  // namespace
