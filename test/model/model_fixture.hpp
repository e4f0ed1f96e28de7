#pragma once
// A small two-task model trained once from the shipped synthetic hand-over data (cheap
// settings), shared by the model-stage tests.
#include <cmath>
#include <cstdlib>
#include <memory>

#include "tandem/io/demonstration.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/model/training.hpp"
#include "test_util.hpp"

namespace tandem::test {

inline model::TrainOptions small_train_options() {
  model::TrainOptions o;
  o.max_points = 30;
  o.budget_us = 1e6;
  o.gpmp.grid = 30;
  o.gpmp.restarts = 1;
  o.retrieval_points = 40;
  o.gp.restarts = 1;
  o.phase_rate = true;  // the `tandem train` default: a style state
  o.style = model::kStyleAuto;
  return o;
}

/// An analytic one-DoF demonstration of n samples `period` apart: the human's hand follows
/// 0.3 + a·sin(πs), the robot's joint a·(1 − cos πs), s = k/(n − 1); velocities estimated from
/// the positions as the loader does.
inline io::Demonstration analytic_demo(double a, int n, double period, bool human) {
  io::Demonstration d;
  d.time = Eigen::VectorXd::LinSpaced(n, 0.0, (n - 1) * period);
  d.position.resize(n, 1);
  for (int k = 0; k < n; ++k) {
    const double s = double(k) / (n - 1);
    d.position(k, 0) = human ? 0.3 + a * std::sin(M_PI * s) : a * (1.0 - std::cos(M_PI * s));
  }
  d.source = "analytic";
  d.dofs = {human ? "hand" : "joint"};
  d.velocity = io::estimate_velocity(d.time, d.position);
  return d;
}

inline std::string synthetic_manifest() { return data_dir() + "/synthetic_handover/manifest.json"; }

/// The small model, trained.
inline model::Bundle train_small_bundle() {
  return model::train_bundle(io::load_manifest(synthetic_manifest()), small_train_options(), "test");
}

/// The small model, once per process. Under ctest it is trained once per test run: the fixture
/// test `fixture.small_bundle` (test/fixture_small_bundle.cpp) saves it to the file that
/// TANDEM_TEST_SMALL_BUNDLE names, and each test process loads that file, which gives the
/// trained model bit for bit (ModelBundle.SaveLoadGivesBitIdenticalPredictions). A test binary
/// run by hand, without the variable, trains it itself.
inline const model::Bundle& small_bundle() {
  static const model::Bundle b = [] {
    const char* file = std::getenv("TANDEM_TEST_SMALL_BUNDLE");
    return file && *file ? model::load_bundle(file) : train_small_bundle();
  }();
  return b;
}

}  // namespace tandem::test
