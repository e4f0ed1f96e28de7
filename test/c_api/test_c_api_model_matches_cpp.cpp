// tandem_model_load + tandem_model_filter give the same filter steps as the C++ model stage,
// bit for bit.
#include <gtest/gtest.h>

#include <cstring>

#include "../model/model_fixture.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "tandem/tandem.h"

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

TEST(CApi, ModelFilterEqualsTheCppModelStage) {
  tandem::test::TempFile f("m.json", "");
  tandem::model::save_bundle(tandem::test::small_bundle(), f.path());
  const tandem::model::Bundle b = tandem::model::load_bundle(f.path());
  tandem_model* model = nullptr;
  ASSERT_EQ(tandem_model_load(f.path().c_str(), &model), TANDEM_OK) << tandem_last_error();
  for (const auto& task : b.tasks) {
    tandem_filter* flt = nullptr;
    ASSERT_EQ(tandem_model_filter(model, task.label.c_str(), &flt), TANDEM_OK) << tandem_last_error();
    const int D = b.state_dim(), F = b.obs_dim();
    Eigen::MatrixXd obs(12, F);
    for (int k = 0; k < 12; ++k) obs.row(k) << 0.95 - 0.04 * k, -0.3 + 0.005 * k, 0.1 + 0.01 * k;
    const RowMajor Sp = 1e-6 * RowMajor::Identity(F, F);
    const auto cpp = tandem::model::filter_sequence(task, obs, Sp);
    Eigen::VectorXd m(D);
    RowMajor P(D, D);
    for (int k = 1; k < 12; ++k) {
      const Eigen::VectorXd pi = obs.row(k).transpose();
      ASSERT_EQ(tandem_filter_step(flt, pi.data(), Sp.data(), m.data(), P.data()), TANDEM_OK) << tandem_last_error();
      const Eigen::VectorXd ref = cpp.mean.row(k).transpose();
      EXPECT_EQ(std::memcmp(m.data(), ref.data(), sizeof(double) * static_cast<size_t>(D)), 0) << "step " << k;
      for (int d = 0; d < D; ++d) EXPECT_EQ(std::sqrt(P(d, d)), cpp.sd(k, d));
    }
    tandem_filter_destroy(flt);
  }
  tandem_model_destroy(model);
}
