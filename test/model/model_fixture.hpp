#pragma once
// A small two-task model trained once from the shipped synthetic hand-over data (cheap
// settings), shared by the model-stage tests.
#include <memory>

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

inline std::string synthetic_manifest() { return data_dir() + "/synthetic_handover/manifest.json"; }

/// Trained once per process.
inline const model::Bundle& small_bundle() {
  static const model::Bundle b = model::train_bundle(io::load_manifest(synthetic_manifest()),
                                                     small_train_options(), "test");
  return b;
}

}  // namespace tandem::test
