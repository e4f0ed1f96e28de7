// `tandem evaluate --quick` end to end on a tiny subset of the recorded data (letters, warp, speed,
// dropouts/noise, Maeda, UCI): every part has rows of both methods, the tables, the JSON and the
// SVG figures are written; bad flags fail with a clear message and write nothing. Not the
// evaluation itself (docs/evaluation.md), which is a benchmark-like run.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <map>
#include <set>

#include "test_util.hpp"

namespace fs = std::filesystem;

TEST(EvaluateCli, QuickRunWritesTablesAndFiguresForBothMethods) {
  const std::string shared = tandem::test::shared_data_dir();
  if (shared.empty()) GTEST_SKIP() << "../shared/data is absent: tandem evaluate needs the letters and Maeda data";
  const fs::path out = fs::temp_directory_path() / ("tandem_eval_" + std::to_string(::getpid()));
  fs::remove_all(out);
  const auto r = tandem::test::run_cli("evaluate --quick --shared-data '" + shared + "' --data '" +
                                       tandem::test::data_dir() + "' -o '" + out.string() + "'");
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("evaluation took"), std::string::npos) << r.output;
  std::ifstream jf(out / "evaluation.json");
  ASSERT_TRUE(jf.good());
  const nlohmann::json j = nlohmann::json::parse(jf);
  for (const std::string part : {"letters", "warp", "speed", "degraded", "maeda", "uci"}) {
    std::set<std::string> methods;
    for (const auto& row : j.at("rows"))
      if (row.at("part") == part) {
        methods.insert(row.at("method").get<std::string>().substr(0, 6));
        const auto& m = row.at("metrics");
        for (const char* k : {"rmse", "max_jump", "truth_max_jump", "mean_sq_jerk", "coverage", "nll", "us_per_update_mean"})
          EXPECT_TRUE(m.at(k).is_number()) << part << " " << k;
        EXPECT_GT(m.at("rmse").get<double>(), 0.0);
        EXPECT_GE(m.at("coverage").get<double>(), 0.0);
        EXPECT_LE(m.at("coverage").get<double>(), 1.0);
      }
    EXPECT_TRUE(methods.count("tandem")) << part;
    EXPECT_TRUE(methods.count("iProMP")) << part;
  }
  // --quick's speed part: 0.5x, 2x and the three changing profiles, every 5th, on the letters,
  // Maeda (three task models pooled) and the synthetic hand-over (two): one target row each, whose
  // ratio is tandem's RMSE over the larger of its own 1x RMSE and the true-progress reference's.
  ASSERT_EQ(j.at("speed_targets").size(), 15u);
  std::map<std::string, int> per_set;
  for (const auto& t : j.at("speed_targets")) {
    ++per_set[t.at("set").get<std::string>()];
    const double bound = std::max(t.at("own_1x_rmse").get<double>(), t.at("true_progress_rmse").get<double>());
    EXPECT_NEAR(t.at("ratio").get<double>(), t.at("rmse").get<double>() / bound, 1e-12);
  }
  EXPECT_EQ(per_set, (std::map<std::string, int>{{"handover", 5}, {"letters", 5}, {"maeda", 5}}));
  for (const auto& row : j.at("rows"))
    if (row.at("part") == "speed" && row.at("set") != "letters") {
      EXPECT_EQ(row.at("models").get<int>(), row.at("set") == "maeda" ? 3 : 2) << row.dump();
    }
  ASSERT_EQ(j.at("recognition").size(), 2u);  // --quick: 30 % and 100 %
  ASSERT_EQ(j.at("maeda_observed_fraction").size(), 1u);  // 30 % (100 % is the LOO row)
  EXPECT_GT(j.at("maeda_observed_fraction")[0].at("tandem").at("rmse_rest").get<double>(), 0.0);
  EXPECT_EQ(j.at("recognition")[0].at("demonstrations").get<int>(), 3);  // one fold per task
  std::ifstream md(out / "evaluation.md");
  const std::string text((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("| every 5th | tandem GP-ADF"), std::string::npos) << text;
  EXPECT_NE(text.find("iProMP (likelihood)"), std::string::npos);
  EXPECT_NE(text.find("### Speed targets"), std::string::npos);
  EXPECT_NE(text.find("| letters | stop 20 % at 50 % | every 5th |"), std::string::npos) << text;
  for (const char* svg : {"letters_stride5.svg", "warp_rmse.svg", "maeda_recognition.svg", "maeda_fold0.svg",
                          "maeda_observed_fraction.svg", "speed_rmse_letters_stride5.svg", "speed_rmse_maeda_stride5.svg",
                          "speed_rmse_handover_stride5.svg", "speed_3_letters.svg", "speed_3_handover.svg"}) {
    std::ifstream f(out / "figures" / svg);
    std::string head;
    std::getline(f, head);
    EXPECT_NE(head.find("<?xml"), std::string::npos) << svg;
  }
  fs::remove_all(out);
}

TEST(EvaluateCli, BadInputFailsClearlyAndWritesNothing) {
  const fs::path out = fs::temp_directory_path() / ("tandem_eval_bad_" + std::to_string(::getpid()));
  fs::remove_all(out);
  auto r = tandem::test::run_cli("evaluate --shared-data /nonexistent/shared --no-plots -o '" + out.string() + "'");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("letters folder not found: /nonexistent/shared"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out));
  r = tandem::test::run_cli("evaluate --only letters,bogus --no-plots -o '" + out.string() + "'");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("unknown part 'bogus'"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(out));
}
