// The `tandem` command line: each bad-CSV case exits non-zero with its reason on stderr, and a
// good run writes the mean and band CSV.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <string>

#include "test_util.hpp"

namespace {
using Result = tandem::test::CliResult;
Result run(const std::string& args) { return tandem::test::run_cli(args); }
}  // namespace

using tandem::test::TempFile;

TEST(Cli, GpmpWritesMeanAndBand) {
  TempFile a("a.csv", "t,x\n0,0\n0.1,0.5\n0.2,0.9\n0.3,1.0\n0.4,0.8\n0.5,0.4\n");
  TempFile b("b.csv", "t,x\n0,0.1\n0.1,0.6\n0.2,1.0\n0.3,1.1\n0.4,0.85\n0.5,0.5\n0.6,0.2\n");
  TempFile out("o.csv", "");
  const Result r = run("gpmp " + a.path() + " " + b.path() + " --columns x --time-column t --points 11 -o " + out.path());
  ASSERT_EQ(r.code, 0) << r.output;
  std::ifstream in(out.path());
  std::string header, line;
  std::getline(in, header);
  EXPECT_EQ(header, "phase,time_s,x_mean,x_lo95,x_hi95,x_sd_latent,x_vel_mean,x_vel_sd");
  int rows = 0;
  while (std::getline(in, line)) ++rows;
  EXPECT_EQ(rows, 11);
}

TEST(Cli, BadCsvGivesReasonAndNonZeroExit) {
  struct Case {
    std::string content, expect;
  };
  const Case cases[] = {
      {"t,y\n0,0\n1,1\n2,2\n3,3\n", "missing column 'x'"},
      {"t,x\n0,0\n1,inf\n2,2\n3,3\n", "column 'x': not a finite number 'inf'"},
      {"t,x\n0,0\n2,1\n1,2\n3,3\n", "time 1 is not greater"},
      {"t,x\n0,0\n1,1\n", "2 samples, at least 4 needed"},
  };
  for (const Case& c : cases) {
    TempFile f("bad.csv", c.content);
    const Result r = run("gpmp " + f.path() + " --columns x --time-column t -o /dev/null");
    EXPECT_EQ(r.code, 1) << r.output;
    EXPECT_NE(r.output.find(c.expect), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(f.path()), std::string::npos) << "message names the file: " << r.output;
  }
  const Result usage = run("gpmp --no-such-flag");
  EXPECT_EQ(usage.code, 2) << usage.output;
}
