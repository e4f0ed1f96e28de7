// Demonstration CSV loading: the good path, every bad-CSV case with its message, and the
// velocity estimate (exact for quadratics on a non-uniform grid).
#include <gtest/gtest.h>

#include "tandem/core/error.hpp"
#include "tandem/io/demonstration.hpp"
#include "test_util.hpp"

using namespace tandem::io;
using tandem::test::TempFile;

namespace {
CsvSchema xy_schema() {
  CsvSchema s;
  s.position_columns = {"x", "y"};
  s.time_column = "t";
  return s;
}
// The message of the tandem::Error thrown by loading `content` ("" if none).
std::string load_error(const std::string& content, const CsvSchema& s = xy_schema()) {
  TempFile f("demo.csv", content);
  try {
    load_demonstration_csv(f.path(), s);
  } catch (const tandem::Error& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Demonstration, LoadsColumnsTimeAndVelocities) {
  TempFile f("d.csv", "t,x,y,vx\n1.0,0,5,1\n1.5,1,4,2\n2.0,4,3,3\n2.5,9,2,4\n");
  CsvSchema s = xy_schema();
  const Demonstration d = load_demonstration_csv(f.path(), s);
  EXPECT_EQ(d.samples(), 4);
  EXPECT_EQ(d.n_dof(), 2);
  EXPECT_DOUBLE_EQ(d.time(0), 0.0);  // shifted to start at 0
  EXPECT_DOUBLE_EQ(d.duration(), 1.5);
  EXPECT_FALSE(d.velocity_from_data);
  // x = 4 t² (t from 0): velocity 8t, exactly, even at the ends.
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(d.velocity(k, 0), 8.0 * d.time(k), 1e-12);
  EXPECT_NEAR(d.velocity(2, 1), -2.0, 1e-12);

  s.velocity_columns = {"vx", "vx"};
  s.velocity_scale = 10.0;
  const Demonstration dv = load_demonstration_csv(f.path(), s);
  EXPECT_TRUE(dv.velocity_from_data);
  EXPECT_DOUBLE_EQ(dv.velocity(3, 0), 40.0);

  CsvSchema period;
  period.position_columns = {"y"};
  period.sampling_period = 0.01;
  const Demonstration dp = load_demonstration_csv(f.path(), period);
  EXPECT_NEAR(dp.duration(), 0.03, 1e-15);
}

TEST(Demonstration, VelocityEstimateIsExactForQuadraticsOnUnevenGrid) {
  Eigen::VectorXd t(5);
  t << 0.0, 0.1, 0.35, 0.4, 0.9;
  Eigen::MatrixXd p(5, 1);
  p.col(0) = (3.0 * t.array().square() - t.array() + 2.0).matrix();
  const Eigen::MatrixXd v = estimate_velocity(t, p);
  for (int k = 0; k < 5; ++k) EXPECT_NEAR(v(k, 0), 6.0 * t(k) - 1.0, 1e-12);
}

TEST(Demonstration, RejectsEachBadFileWithItsReason) {
  const std::string ok = "t,x,y\n0,0,0\n1,1,1\n2,2,2\n3,3,3\n";
  EXPECT_EQ(load_error(ok), "");
  EXPECT_NE(load_error("t,x\n0,0\n1,1\n2,2\n3,3\n").find("missing column 'y'"), std::string::npos);
  EXPECT_NE(load_error("t,x,y\n0,0,0\n1,nan,1\n2,2,2\n3,3,3\n").find(":3: column 'x': not a finite number 'nan'"),
            std::string::npos);
  EXPECT_NE(load_error("t,x,y\n0,0,0\n1,abc,1\n2,2,2\n3,3,3\n").find("not a finite number 'abc'"),
            std::string::npos);
  EXPECT_NE(load_error("t,x,y\n0,0,0\n1,1e999,1\n2,2,2\n3,3,3\n").find("not a finite number"),
            std::string::npos);
  EXPECT_NE(load_error("t,x,y\n0,0,0\n1,1,1\n1,2,2\n3,3,3\n").find(":4: time 1 is not greater"),
            std::string::npos);
  EXPECT_NE(load_error("t,x,y\n0,0,0\n1,1,1\n").find("2 samples, at least 4 needed"), std::string::npos);
  EXPECT_NE(load_error("t,x,y\n0,0,0\n1,1\n2,2,2\n3,3,3\n").find(":3: 2 fields, header has 3"),
            std::string::npos);
  EXPECT_NE(load_error("").find("empty file"), std::string::npos);
  CsvSchema no_time;
  no_time.position_columns = {"x"};
  EXPECT_NE(load_error(ok, no_time).find("invalid schema"), std::string::npos);
  EXPECT_THROW(load_demonstration_csv("/nonexistent/file.csv", xy_schema()), tandem::Error);
}

// Finite values whose times or velocities overflow or collapse in double precision (found by
// test/fuzz/demonstration_csv): each file is refused with its reason instead of loading Inf.
TEST(Demonstration, RejectsFiniteValuesThatOverflowOnceLoaded) {
  EXPECT_NE(load_error("t,x,y\n-1e308,0,0\n1e308,1,0\n1.5e308,2,0\n1.7e308,3,0\n").find("sample 2: span too wide"),
            std::string::npos);
  EXPECT_NE(load_error("t,x,y\n-1e17,0,0\n1,1,0\n1.0000000000000002,2,0\n3,3,0\n").find("sample 3"),
            std::string::npos);
  EXPECT_NE(load_error("t,x,y\n0,0,0\n1,1e308,0\n2,-1e308,0\n3,1e308,0\n").find("estimated velocity is not finite"),
            std::string::npos);
  CsvSchema vs = xy_schema();
  vs.velocity_columns = {"vx", "vy"};
  vs.velocity_scale = 1000.0;
  EXPECT_NE(load_error("t,x,y,vx,vy\n0,0,0,1e306,0\n1,1,0,0,0\n2,2,0,0,0\n3,3,0,0,0\n", vs).find("overflows"),
            std::string::npos);
  // The same shapes at ordinary magnitudes load.
  EXPECT_EQ(load_error("t,x,y,vx,vy\n0,0,0,1e3,0\n1,1,0,0,0\n2,2,0,0,0\n3,3,0,0,0\n", vs), "");
}

TEST(Demonstration, SeveralFilesAreAllOrNothing) {
  TempFile good("a.csv", "t,x,y\n0,0,0\n1,1,1\n2,2,2\n3,3,3\n");
  TempFile bad("b.csv", "t,x,y\n0,0,0\n1,1,1\n");
  EXPECT_EQ(load_demonstrations({good.path(), good.path()}, xy_schema()).size(), 2u);
  EXPECT_THROW(load_demonstrations({good.path(), bad.path()}, xy_schema()), tandem::Error);
}
