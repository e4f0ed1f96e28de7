// validate_pose(): one test per rejection reason, each against a pose that is otherwise good.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "tandem/io/pose_check.hpp"

namespace tt = tandem::io;

namespace {

constexpr std::int64_t kNow = 1700000000000000;  // µs since the epoch

tandem::human_pose_t good_pose() {
  tandem::human_pose_t m{};
  m.utime = kNow - 2000;
  m.seq = 10;
  m.source_id = 3;
  m.position[0] = 0.4;
  m.position[1] = -0.1;
  m.position[2] = 0.3;
  const double q[4] = {0.5, 0.5, -0.5, 0.5};  // unit
  for (int i = 0; i < 4; ++i) m.orientation[i] = q[i];
  const double c[3][3] = {{4e-4, 1e-5, 0}, {1e-5, 2e-4, -3e-5}, {0, -3e-5, 1e-4}};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m.position_cov[i][j] = c[i][j];
  return m;
}

tt::PoseCheck check(const tandem::human_pose_t& m, const tt::SourceOrder* last = nullptr,
                    const tt::PoseCheckConfig& cfg = {}) {
  return tt::validate_pose(m, cfg, kNow, last);
}

}  // namespace

TEST(PoseCheck, GoodPoseIsAccepted) {
  EXPECT_EQ(check(good_pose()), tt::PoseCheck::ok);
  tandem::human_pose_t m = good_pose();
  for (auto& row : m.position_cov)
    for (double& x : row) x = 0;  // an exact observation is PSD
  EXPECT_EQ(check(m), tt::PoseCheck::ok);
  EXPECT_STREQ(tt::to_string(tt::PoseCheck::ok), "ok");
}

TEST(PoseCheck, NonFiniteAnywhereIsRejected) {
  const double bad[] = {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity()};
  for (double b : bad) {
    for (int i = 0; i < 3; ++i) {
      auto m = good_pose();
      m.position[i] = b;
      EXPECT_EQ(check(m), tt::PoseCheck::non_finite);
    }
    for (int i = 0; i < 4; ++i) {
      auto m = good_pose();
      m.orientation[i] = b;
      EXPECT_EQ(check(m), tt::PoseCheck::non_finite);
    }
    for (int i = 0; i < 9; ++i) {
      auto m = good_pose();
      m.position_cov[i / 3][i % 3] = b;
      EXPECT_EQ(check(m), tt::PoseCheck::non_finite);
    }
  }
  EXPECT_STREQ(tt::to_string(tt::PoseCheck::non_finite), "non_finite");
}

TEST(PoseCheck, AsymmetricCovarianceIsRejected) {
  auto m = good_pose();
  m.position_cov[0][2] = 1e-6;  // [2][0] stays 0
  EXPECT_EQ(check(m), tt::PoseCheck::not_symmetric);
  // Round-off-sized asymmetry (relative 1e-12) passes.
  m = good_pose();
  m.position_cov[0][1] *= 1 + 1e-12;
  EXPECT_EQ(check(m), tt::PoseCheck::ok);
}

TEST(PoseCheck, IndefiniteCovarianceIsRejected) {
  auto m = good_pose();
  m.position_cov[1][1] = -1e-4;  // a negative variance
  EXPECT_EQ(check(m), tt::PoseCheck::not_psd);
  // Positive diagonal but indefinite: [[1, 2], [2, 1]] has eigenvalue −1.
  m = good_pose();
  m.position_cov[0][0] = m.position_cov[1][1] = 1e-4;
  m.position_cov[0][1] = m.position_cov[1][0] = 2e-4;
  EXPECT_EQ(check(m), tt::PoseCheck::not_psd);
  // Rank-one PSD (v vᵀ) is accepted despite round-off in its zero eigenvalues.
  m = good_pose();
  const double v[3] = {0.01, -0.02, 0.005};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m.position_cov[i][j] = v[i] * v[j];
  EXPECT_EQ(check(m), tt::PoseCheck::ok);
}

TEST(PoseCheck, NonUnitQuaternionIsRejected) {
  auto m = good_pose();
  for (double& x : m.orientation) x *= 1.01;
  EXPECT_EQ(check(m), tt::PoseCheck::bad_quaternion);
  m = good_pose();
  for (double& x : m.orientation) x = 0;
  EXPECT_EQ(check(m), tt::PoseCheck::bad_quaternion);
  m = good_pose();
  for (double& x : m.orientation) x *= 1 + 1e-4;  // float-precision trackers are fine
  EXPECT_EQ(check(m), tt::PoseCheck::ok);
}

TEST(PoseCheck, FutureAndStaleTimestampsAreRejected) {
  const tt::PoseCheckConfig cfg;  // 100 ms age, 5 ms future
  auto m = good_pose();
  m.utime = kNow + cfg.max_future_us + 1;
  EXPECT_EQ(check(m), tt::PoseCheck::future);
  m.utime = kNow + cfg.max_future_us;
  EXPECT_EQ(check(m), tt::PoseCheck::ok);
  m.utime = kNow - cfg.max_age_us - 1;
  EXPECT_EQ(check(m), tt::PoseCheck::stale);
  m.utime = kNow - cfg.max_age_us;
  EXPECT_EQ(check(m), tt::PoseCheck::ok);
  // Extreme stamps do not overflow.
  m.utime = std::numeric_limits<std::int64_t>::max();
  EXPECT_EQ(check(m), tt::PoseCheck::future);
  m.utime = std::numeric_limits<std::int64_t>::min();
  EXPECT_EQ(check(m), tt::PoseCheck::stale);
  // With check_time off only the order matters.
  tt::PoseCheckConfig off;
  off.check_time = false;
  EXPECT_EQ(check(m, nullptr, off), tt::PoseCheck::ok);
}

TEST(PoseCheck, OutOfOrderPerSourceIsRejected) {
  tt::SourceTable table;
  tt::SourceOrder* s3 = table.find(3);
  ASSERT_NE(s3, nullptr);
  auto m = good_pose();
  ASSERT_EQ(check(m, s3), tt::PoseCheck::ok);
  tt::accept(m, *s3);
  EXPECT_EQ(check(m, s3), tt::PoseCheck::out_of_order);  // the same seq again
  auto older = good_pose();
  older.seq = 9;
  older.utime = m.utime + 10;
  EXPECT_EQ(check(older, s3), tt::PoseCheck::out_of_order);
  auto back_in_time = good_pose();
  back_in_time.seq = 11;
  back_in_time.utime = m.utime - 1;
  EXPECT_EQ(check(back_in_time, s3), tt::PoseCheck::out_of_order);
  auto next = good_pose();
  next.seq = 11;
  next.utime = m.utime + 4000;
  EXPECT_EQ(check(next, s3), tt::PoseCheck::ok);
  // Another source keeps its own order.
  tt::SourceOrder* s4 = table.find(4);
  ASSERT_NE(s4, nullptr);
  EXPECT_NE(s4, s3);
  EXPECT_EQ(check(older, s4), tt::PoseCheck::ok);
  EXPECT_EQ(table.find(3), s3);
  EXPECT_EQ(table.size(), 2);
  for (int id = 100; table.size() < tt::SourceTable::kSources; ++id) ASSERT_NE(table.find(id), nullptr);
  EXPECT_EQ(table.find(-7), nullptr);  // full
  EXPECT_EQ(table.find(4), s4);
}

TEST(PoseCheck, ConfigIsValidated) {
  tt::PoseCheckConfig c;
  EXPECT_EQ(c.validate(), "");
  c.max_age_us = 0;
  EXPECT_NE(c.validate().find("max_age_us"), std::string::npos) << c.validate();
  c = {};
  c.quaternion_tol = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(c.validate().find("quaternion_tol"), std::string::npos) << c.validate();
}
