// The synthetic YuMi hand-over data: inside the joint limits, reproducible (the shipped files
// are exactly what the documented command writes), and a model trained on them filters a
// held-out hand-over without a failed step, inside the joint limits, printing its RMSE beside the
// prior mean's (docs/model.md: tandem does not beat the prior mean on this data yet).
#include <gtest/gtest.h>

#include <filesystem>

#include "../model/model_fixture.hpp"
#include "tandem/eval/synthetic_handover.hpp"
#include "tandem/io/manifest.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "tandem/model/training.hpp"

namespace eval = tandem::eval;
namespace io = tandem::io;
namespace model = tandem::model;
namespace fs = std::filesystem;

TEST(SyntheticHandover, JointsStayInsideTheYumiLimitsAndHandsMove) {
  eval::SyntheticHandoverOptions o;
  o.demos_per_task = 20;
  o.seed = 99;
  const auto demos = eval::generate_synthetic_handover(o);
  ASSERT_EQ(demos.size(), 40u);
  const auto& lo = eval::yumi_right_arm_lower();
  const auto& hi = eval::yumi_right_arm_upper();
  for (const auto& d : demos) {
    for (int j = 0; j < 7; ++j) {
      EXPECT_GE(d.joints.col(j).minCoeff(), lo[static_cast<size_t>(j)]);
      EXPECT_LE(d.joints.col(j).maxCoeff(), hi[static_cast<size_t>(j)]);
    }
    // The hand travels at least 0.3 m and the arm moves.
    EXPECT_GT((d.hand.row(d.hand.rows() - 1) - d.hand.row(0)).norm(), 0.3);
    EXPECT_GT((d.joints.row(d.joints.rows() - 1) - d.joints.row(0)).norm(), 0.3);
    // Velocity limits (yumi-kinematics.md §3): 180 deg/s on axes 1, 2, 7, 3, 400 deg/s on 4-6.
    for (Eigen::Index k = 1; k < d.time.size(); ++k)
      for (int j = 0; j < 7; ++j)
        EXPECT_LT(std::abs(d.joints(k, j) - d.joints(k - 1, j)) / o.period, j < 4 ? 3.14159 : 6.98132);
  }
}

TEST(SyntheticHandover, ShippedFilesAreWhatTheGeneratorWrites) {
  const std::string shipped = tandem::test::data_dir() + "/synthetic_handover";
  const fs::path tmp = fs::temp_directory_path() / ("tandem_synth_" + std::to_string(::getpid()));
  eval::SyntheticHandoverOptions o;  // the defaults = the documented command
  eval::write_synthetic_handover(eval::generate_synthetic_handover(o), o, tmp.string());
  int files = 0;
  for (const auto& e : fs::directory_iterator(tmp)) {
    const fs::path other = fs::path(shipped) / e.path().filename();
    ASSERT_TRUE(fs::exists(other)) << other;
    EXPECT_EQ(tandem::test::read_file(e.path().string()), tandem::test::read_file(other.string()))
        << e.path().filename();
    ++files;
  }
  EXPECT_EQ(files, 17);
  fs::remove_all(tmp);
}

TEST(SyntheticHandover, FilterRunsOnAHeldOutHandoverInsideTheLimits) {
  const io::Manifest m = io::load_manifest(tandem::test::synthetic_manifest());
  model::TrainOptions o = tandem::test::small_train_options();
  o.max_points = 100;
  double se_f = 0, se_p = 0;
  long n = 0;
  for (int t = 0; t < 2; ++t) {
    const io::PairedDemonstrations p = io::load_task(m, t);
    const size_t out = p.human.size() - 1;  // hold out the last demonstration
    std::vector<tandem::io::Demonstration> h(p.human.begin(), p.human.begin() + static_cast<long>(out));
    std::vector<tandem::io::Demonstration> r(p.robot.begin(), p.robot.begin() + static_cast<long>(out));
    const model::TaskModel tm = model::train_task("t", h, r, m.sampling_period, o);
    const Eigen::MatrixXd obs = model::resample(p.human[out], m.sampling_period);
    const Eigen::MatrixXd gt = model::resample(p.robot[out], m.sampling_period);
    const model::FilteredSequence fs = model::filter_sequence(tm, obs, Eigen::MatrixXd::Zero(3, 3));
    for (int s : fs.status) EXPECT_EQ(s, 0);
    for (int j = 0; j < 7; ++j) {
      EXPECT_GE(fs.mean.col(j).minCoeff(), eval::yumi_right_arm_lower()[static_cast<size_t>(j)]);
      EXPECT_LE(fs.mean.col(j).maxCoeff(), eval::yumi_right_arm_upper()[static_cast<size_t>(j)]);
    }
    for (Eigen::Index k = 0; k < gt.rows(); ++k) {
      // Prior mean: the training demonstrations' mean at the same time step (held at the end).
      Eigen::RowVectorXd prior = Eigen::RowVectorXd::Zero(7);
      for (const auto& d : r) prior += model::resample(d, m.sampling_period).row(std::min<Eigen::Index>(k, model::resample(d, m.sampling_period).rows() - 1));
      prior /= double(r.size());
      se_f += (fs.mean.row(k).head(7) - gt.row(k)).squaredNorm();
      se_p += (prior - gt.row(k)).squaredNorm();
      n += 7;
    }
  }
  const double rf = std::sqrt(se_f / n), rp = std::sqrt(se_p / n);
  std::printf("[ synthetic hand-over, held-out demo per task ] joint RMSE: filtered %.4f rad, prior mean %.4f rad\n", rf, rp);
  EXPECT_LT(rf, 5.0 * rp) << "the filter diverged";
}
