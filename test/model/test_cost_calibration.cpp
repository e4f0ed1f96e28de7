// The step cost model fitted to the training machine (model/cost_calibration.hpp): the fit
// against samples of a known line, the timing model's structure against the trained model's,
// and a training with measure_cost recording what it measured. No assertion depends on how fast
// the machine is.
#include <gtest/gtest.h>

#include <algorithm>
#include <nlohmann/json.hpp>
#include <random>

#include "model_fixture.hpp"
#include "tandem/core/error.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/model/cost_calibration.hpp"
#include "tandem/model/training.hpp"

using namespace tandem;

namespace {

std::vector<model::CostSample> line_samples(const model::StepCostModel& base, double overhead, double scale) {
  std::vector<model::CostSample> s;
  for (int n : {40, 80, 160}) {
    const double counted = base.step_us(n, n, 7, 3);
    s.push_back({n, n, overhead + scale * (counted - base.overhead_us), counted});
  }
  return s;
}

}  // namespace

TEST(StepCostCalibration, FitRecoversAKnownScaleAndOverhead) {
  const model::StepCostModel base;
  const model::CostCalibration c = model::fit_step_cost(base, line_samples(base, 42.0, 2.5));
  EXPECT_NEAR(c.scale, 2.5, 1e-9);
  EXPECT_NEAR(c.cost.overhead_us, 42.0, 1e-6);
  EXPECT_NEAR(c.cost.ns_per_flop, 2.5 * base.ns_per_flop, 1e-12);
  EXPECT_NEAR(c.cost.ns_per_exp, 2.5 * base.ns_per_exp, 1e-12);
  // The fitted model gives the measured times back, at the samples and between them.
  for (const model::CostSample& x : c.samples) EXPECT_NEAR(c.cost.step_us(x.n_f, x.n_h, 7, 3), x.measured_us, 1e-6);
  EXPECT_NEAR(c.cost.step_us(120, 120, 7, 3), 42.0 + 2.5 * (base.step_us(120, 120, 7, 3) - base.overhead_us), 1e-6);
}

TEST(StepCostCalibration, NegativeOverheadIsRefittedThroughTheOrigin) {
  const model::StepCostModel base;
  const std::vector<model::CostSample> s = line_samples(base, -50.0, 3.0);
  const model::CostCalibration c = model::fit_step_cost(base, s);
  EXPECT_EQ(c.cost.overhead_us, 0.0);
  double sgt = 0, sgg = 0;  // least squares through the origin, written out
  for (const auto& x : s) {
    const double g = x.counted_us - base.overhead_us;
    sgt += g * x.measured_us, sgg += g * g;
  }
  EXPECT_NEAR(c.scale, sgt / sgg, 1e-12);
  std::vector<model::CostSample> zero = s;
  for (auto& x : zero) x.measured_us = 0.0;
  EXPECT_THROW(model::fit_step_cost(base, zero), tandem::Error);
  EXPECT_THROW(model::fit_step_cost(base, {}), tandem::Error);
}

TEST(StepCostCalibration, TimingModelHasTheShapeOfTheTask) {
  std::mt19937_64 rng(3);
  model::StepShape s;
  const int D = 5, F = 2, pool = 60;
  s.Xf = test::randn(pool, D, rng);
  s.Yf = 0.1 * test::randn(pool, D, rng);
  s.Yf.col(3).setZero();        // a delta output that never moves: static
  s.Yf.col(4).setConstant(0.7); // an absolute output held: static
  s.Xh = test::randn(pool, D, rng);
  s.Yh = test::randn(pool, F, rng);
  s.targets = {filter::Targets::absolute, filter::Targets::absolute, filter::Targets::delta, filter::Targets::delta,
               filter::Targets::absolute};
  const filter::GpAdfModel m = model::timing_model(s, 25, 40);
  EXPECT_EQ(m.f().n(), 25);
  EXPECT_EQ(m.h().n(), 40);
  EXPECT_EQ(m.f().d(), D);
  EXPECT_EQ(m.h().e(), F);
  EXPECT_EQ(m.static_outputs(), (std::vector<int>{3, 4}));
  EXPECT_FALSE(m.f().shared_length_scales());  // the per-output path a trained model takes
  EXPECT_FALSE(m.h().shared_length_scales());
  EXPECT_EQ(m.targets(), s.targets);
  model::StepShape bad = s;
  bad.targets.pop_back();
  EXPECT_THROW(model::timing_model(bad, 25, 25), tandem::Error);
  EXPECT_THROW(model::timing_model(s, 0, 25), tandem::Error);
}

TEST(StepCostCalibration, TrainingWithMeasuredCostRecordsItAndSavesIt) {
  model::TrainOptions o = test::small_train_options();
  o.measure_cost = true;
  o.budget_us = 1e6;  // N set by max_points (30), whatever this machine's speed
  io::Manifest m = io::load_manifest(test::synthetic_manifest());
  m.tasks.resize(1);
  const model::Bundle b = model::train_bundle(m, o, "test");
  const model::TaskModel& t = b.tasks[0];
  ASSERT_TRUE(t.cost_measured);
  // min_points and 1/4, 1/2, 1 of max_points (7 < 10 is left out), then 1–3 anchors at the sizes
  // the budget chose.
  ASSERT_GE(t.cost_samples.size(), 4u);
  ASSERT_LE(t.cost_samples.size(), 6u);
  EXPECT_EQ(t.cost_samples[0].n_f, 10);
  EXPECT_EQ(t.cost_samples[1].n_f, 15);
  EXPECT_EQ(t.cost_samples[2].n_h, 30);
  EXPECT_EQ(t.cost_samples.back().n_f, t.filter->f().n());
  EXPECT_EQ(t.cost_samples.back().n_h, t.filter->h().n());
  for (const auto& x : t.cost_samples) {
    EXPECT_GT(x.measured_us, 0.0);
    EXPECT_GT(x.counted_us, 0.0);
  }
  EXPECT_GT(t.step_cost.ns_per_flop, 0.0);
  EXPECT_GE(t.step_cost.overhead_us, 0.0);
  // The estimate stored is the fitted model's for the sizes chosen.
  int moving = 0;
  for (int a = 0; a < t.filter->f().e(); ++a)
    moving += std::find(t.filter->static_outputs().begin(), t.filter->static_outputs().end(), a) ==
              t.filter->static_outputs().end();
  EXPECT_NEAR(t.estimated_step_us,
              t.step_cost.step_us(t.filter->f().n(), t.filter->h().n(), t.filter->f().d(), t.filter->h().e(), moving),
              1e-9 * t.estimated_step_us);
  test::TempFile file("cost.json", "");
  model::save_bundle(b, file.path());
  const model::Bundle back = model::load_bundle(file.path());
  ASSERT_TRUE(back.tasks[0].cost_measured);
  EXPECT_EQ(back.tasks[0].step_cost.ns_per_exp, t.step_cost.ns_per_exp);
  EXPECT_EQ(back.tasks[0].cost_samples.size(), t.cost_samples.size());
  EXPECT_EQ(back.tasks[0].cost_samples[2].measured_us, t.cost_samples[2].measured_us);
  // A damaged record is refused with its field named.
  for (const char* bad : {R"([[0, 5, 1, 1]])", R"([[5, 5, -1, 1]])", R"([[5.5, 5, 1, 1]])", R"([[5, 5, 1]])"}) {
    nlohmann::json j = nlohmann::json::parse(test::read_file(file.path()));
    j["tasks"][0]["step_cost"]["samples"] = nlohmann::json::parse(bad);
    test::TempFile damaged("bad.json", j.dump());
    try {
      model::load_bundle(damaged.path());
      ADD_FAILURE() << bad << " was accepted";
    } catch (const tandem::Error& e) {
      EXPECT_NE(std::string(e.what()).find("step_cost.samples"), std::string::npos) << e.what();
    }
  }
  // Without measure_cost nothing is recorded and the file has no "step_cost".
  EXPECT_FALSE(test::small_bundle().tasks[0].cost_measured);
}
