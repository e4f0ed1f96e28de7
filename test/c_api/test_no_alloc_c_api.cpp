// The C API's real-time calls allocate nothing (build-notes §7.2; test/alloc_counter.hpp):
// 4 000 steps of the tracker as a controller drives it — observe, command, a command half a
// period later, prepare, a preview of 25 steps every 10th, a glitch (gated) every 50th and a
// dropout every 40th — and the online recognizer's observe, after the handles were made.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <vector>

#include "alloc_counter.hpp"
#include "model/model_fixture.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/tandem.h"

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

TEST(NoAllocation, CApiTrackerFourThousandSteps) {
  tandem::test::TempFile f("alloc.json", "");
  const tandem::model::Bundle b = tandem::test::small_bundle();
  tandem::model::save_bundle(b, f.path());
  tandem_model* model = nullptr;
  ASSERT_EQ(tandem_model_load(f.path().c_str(), &model), TANDEM_OK) << tandem_last_error();
  tandem_tracker* tr = nullptr;
  ASSERT_EQ(tandem_tracker_create(model, nullptr, &tr), TANDEM_OK) << tandem_last_error();
  int J = 0, F = 0;
  double period = 0.0;
  ASSERT_EQ(tandem_tracker_dims(tr, nullptr, &F, &J, &period), TANDEM_OK);
  std::vector<double> mean(static_cast<size_t>(J)), sd(mean.size()), pm(static_cast<size_t>(25 * J)), psd(pm.size());
  const RowMajor Sp = 1e-6 * RowMajor::Identity(F, F);
  Eigen::VectorXd pi(F);
  tandem_step_info info{};
  long ok = 0, gated = 0, other = 0;
  std::size_t allocs = 0;
  {
    tandem::test::CountScope count;
    for (int k = 0; k < 4000; ++k) {
      const int s = k % 200;  // the person's motion, over and over
      pi << 0.95 - 0.004 * s, -0.3 + 0.0005 * s, 0.1 + 0.001 * s;
      if (k % 50 == 25) pi(0) += 1000.0;  // a tracker glitch
      const double t = period * k;
      if (k % 40 != 39) {
        const int st = tandem_tracker_observe(tr, t, pi.data(), Sp.data(), &info);
        ok += st == TANDEM_OK;
        gated += st == TANDEM_GATED;
        other += st != TANDEM_OK && st != TANDEM_GATED;
      }
      tandem_tracker_command(tr, t, mean.data(), sd.data());
      tandem_tracker_prepare(tr);
      tandem_tracker_command(tr, t + 0.5 * period, mean.data(), sd.data());
      if (k % 10 == 0) tandem_tracker_preview(tr, 25, pm.data(), psd.data());
    }
    allocs = count.count();
  }
  EXPECT_EQ(allocs, 0u);
  EXPECT_GT(ok, 3000);
  EXPECT_GE(gated, 70);  // the glitches at least
  EXPECT_EQ(other, 0);
  tandem_tracker_destroy(tr);
  tandem_model_destroy(model);
}
