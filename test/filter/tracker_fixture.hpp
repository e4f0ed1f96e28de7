#pragma once
// The tracker tests' fixture: the daemon tests' small synthetic bundle (runtime/loop_fixture.hpp,
// period 4 ms, 30 training points), 40 observations along its path and a 1 mm pose σ.
#include <gtest/gtest.h>

#include "runtime/loop_fixture.hpp"
#include "tandem/filter/tracker.hpp"

namespace tandem::test {

struct TrackerFixture : ::testing::Test {
  model::Bundle bundle = loop_bundle(0.004, 30);
  const model::TaskModel& task = bundle.tasks[0];
  const filter::GpAdfModel& model = *task.filter;
  Eigen::MatrixXd obs = loop_observations(40);
  Eigen::MatrixXd Spi = 1e-6 * Eigen::MatrixXd::Identity(3, 3);
};

}  // namespace tandem::test
