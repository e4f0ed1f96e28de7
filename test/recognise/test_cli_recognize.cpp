// `tandem recognizer-train` and `tandem recognize`: a JSON written by one is read by the other
// and recognises a new stream; bad files exit 1 with their reason.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "test_util.hpp"

namespace {
using Result = tandem::test::CliResult;
Result run(const std::string& args) { return tandem::test::run_cli(args); }

// A stream moving along x (task "x") or y (task "y"), slightly bent, T samples.
std::string stream_csv(bool along_x, int T, double bend) {
  std::ostringstream s;
  s << "t,a,b\n";
  for (int k = 0; k < T; ++k) {
    const double u = static_cast<double>(k) / (T - 1), w = bend * u * u;
    s << 0.01 * k << "," << (along_x ? u : w) << "," << (along_x ? w : u) << "\n";
  }
  return s.str();
}
}  // namespace

using tandem::test::TempFile;

TEST(CliRecognize, TrainThenRecognizeANewStream) {
  std::vector<std::unique_ptr<TempFile>> files;
  std::string tx = "x=", ty = "y=";
  for (int r = 0; r < 5; ++r) {
    files.push_back(std::make_unique<TempFile>("x.csv", stream_csv(true, 50 + 8 * r, 0.04 * (r - 2))));
    tx += (r ? "," : "") + files.back()->path();
    files.push_back(std::make_unique<TempFile>("y.csv", stream_csv(false, 55 + 6 * r, 0.05 * (r - 2))));
    ty += (r ? "," : "") + files.back()->path();
  }
  TempFile json("r.json", "");
  Result r = run("recognizer-train --task " + tx + " --task " + ty +
                 " --columns a,b --time-column t -o " + json.path());
  ASSERT_EQ(r.code, 0) << r.output;
  TempFile probe("p.csv", stream_csv(false, 70, 0.03));
  TempFile out("o.csv", "");
  r = run("recognize " + probe.path() + " --recognizer " + json.path() +
          " --columns a,b --time-column t -o " + out.path());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("decision: y"), std::string::npos) << r.output;
  std::ifstream in(out.path());
  std::string header, line, last;
  std::getline(in, header);
  EXPECT_EQ(header, "k,time_s,eta_x,eta_y,decision");
  int rows = 0;
  while (std::getline(in, line)) {
    ++rows;
    last = line;
  }
  EXPECT_EQ(rows, 70);
  EXPECT_NE(last.find(",y"), std::string::npos) << last;

  // Bad inputs exit 1 with the reason.
  TempFile broken("b.json", "{ not json");
  r = run("recognize " + probe.path() + " --recognizer " + broken.path() + " --columns a,b --time-column t");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("not valid JSON"), std::string::npos) << r.output;
  std::ifstream jin(json.path());
  nlohmann::json rec = nlohmann::json::parse(jin);
  ASSERT_TRUE(rec.contains("tasks"));
  rec["tasks"] = nlohmann::json::array();  // the strict reader rejects unknown fields: empty it in place
  TempFile no_tasks("n.json", rec.dump());
  r = run("recognize " + probe.path() + " --recognizer " + no_tasks.path() + " --columns a,b --time-column t");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("no tasks"), std::string::npos) << r.output;
  r = run("recognize " + probe.path() + " --recognizer " + json.path() + " --columns a --time-column t");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("expects 2"), std::string::npos) << r.output;
  r = run("recognize " + probe.path() + " --recognizer " + json.path() +
          " --columns a,b --time-column t --threshold 0.3");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("threshold"), std::string::npos) << r.output;
  r = run("recognizer-train --task " + tx + " --columns a,b --time-column t -o " + json.path());
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("at least 2 tasks"), std::string::npos) << r.output;

  // --point-fills: one more training row per stream at each inner feature point (5 points: 3).
  // --partial-classifiers: the complete windows' rows as without, and a second set on the
  // streams' beginnings at the inner feature points (30 rows).
  auto training_rows = [&](const std::string& flags, const char* set = "training") {
    TempFile j("f.json", "");
    const Result t = run("recognizer-train --task " + tx + " --task " + ty + " --columns a,b --time-column t --window 0.3 "
                         "--points 5 " + flags + " -o " + j.path());
    EXPECT_EQ(t.code, 0) << t.output;
    std::ifstream fin(j.path());
    const nlohmann::json doc = nlohmann::json::parse(fin);
    if (std::string(set) != "training" && !doc.contains(set)) return std::size_t{0};
    const nlohmann::json& part = std::string(set) == "training" ? doc : doc.at(set);
    return part.at("training").at("task").size();
  };
  EXPECT_EQ(training_rows(""), 10u);
  EXPECT_EQ(training_rows("--point-fills"), 40u);
  EXPECT_EQ(training_rows("--partial-classifiers"), 10u);
  EXPECT_EQ(training_rows("--partial-classifiers", "partial"), 30u);
  // The later window (default --later-window 1): one row per stream that goes on after it;
  // --later-window 0: none. A value outside [0, 1] is refused.
  EXPECT_EQ(training_rows("", "later"), 10u);
  EXPECT_EQ(training_rows("--later-window 0", "later"), 0u);
  r = run("recognizer-train --task " + tx + " --task " + ty + " --columns a,b --time-column t --later-window 1.5 -o " +
          json.path());
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.output.find("later-window"), std::string::npos) << r.output;
}
