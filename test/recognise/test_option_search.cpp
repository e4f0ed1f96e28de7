// The recognizer settings search (recognise/option_search.hpp): on a problem whose answer is
// known — two tasks that share the first 40 % of their motion and part afterwards — it must
// reject the windows that end inside the shared part, its fold counts must equal a
// leave-one-out written out here, and the chosen settings and their reason must reach the
// trained recognizer and its JSON.
#include <gtest/gtest.h>


#include "tandem/core/error.hpp"
#include "tandem/recognise/option_search.hpp"
#include "tandem/recognise/recognizer_json.hpp"
#include "shared_start_fixture.hpp"

using namespace tandem::recognise;
using tandem::io::Demonstration;

namespace {

// Both tasks rise along +c for the first 40 % of the time, then task "x" goes along +x and
// task "y" along +y; 2 % noise on the turn, durations 1.5–2.2 s at 20 Hz.
std::vector<TaskData> shared_start_tasks(unsigned seed) { return tandem::test::shared_start_tasks(seed, 5, 0.4, 0.02, 3); }

}  // namespace

TEST(RecogniseOptionSearch, RejectsWindowsInsideTheSharedStartAndCountsAsALeaveOneOut) {
  const auto tasks = shared_start_tasks(5);
  OptionSearchReport rep;
  const RecognizerOptions o = search_recognizer_options(tasks, RecognizerOptions{}, default_search_grid(), &rep);
  ASSERT_EQ(rep.folds, 10);  // 10 streams: leave-one-out
  ASSERT_EQ(rep.scores.size(), default_search_grid().size());
  const CandidateScore& best = rep.scores[static_cast<size_t>(rep.chosen)];
  EXPECT_EQ(best.wrong, 0);
  EXPECT_EQ(best.clean, 10);
  EXPECT_GE(o.features.length, 0.45);  // 0.3 of the duration ends before the tasks part
  EXPECT_EQ(o.features.length, best.candidate.window);
  EXPECT_EQ(o.decision.min_progress, best.candidate.min_progress);
  // The 0.3 windows cannot tell the tasks apart: no clean stream there.
  for (const CandidateScore& s : rep.scores) {
    if (s.candidate.window == 0.3 && s.trained) {
      EXPECT_LT(s.clean, 10) << s.candidate.min_progress;
    }
  }

  // The chosen candidate's counts, by a leave-one-out written out here.
  int clean = 0, wrong = 0;
  for (size_t c = 0; c < 2; ++c)
    for (size_t r = 0; r < tasks[c].demos.size(); ++r) {
      auto train = tasks;
      train[c].demos.erase(train[c].demos.begin() + static_cast<long>(r));
      const TaskRecognizer m = train_task_recognizer(train, o);
      Eigen::VectorXi dec;
      recognise_stream(m, tasks[c].demos[r].position, nullptr, &dec);
      bool bad = false;
      int changes = 0;
      for (Eigen::Index k = 0; k < dec.size(); ++k) {
        bad = bad || (dec(k) != kUnknownTask && dec(k) != static_cast<int>(c));
        changes += dec(k) != (k == 0 ? kUnknownTask : dec(k - 1));
      }
      wrong += bad;
      clean += !bad && changes == 1 && dec(dec.size() - 1) == static_cast<int>(c);
    }
  EXPECT_EQ(clean, best.clean);
  EXPECT_EQ(wrong, best.wrong);
}

TEST(RecogniseOptionSearch, DeadBandIsAQuarterOfTheFeatureSpacing) {
  const auto tasks = shared_start_tasks(6);
  std::vector<Demonstration> all;
  for (const auto& t : tasks) all.insert(all.end(), t.demos.begin(), t.demos.end());
  const SearchCandidate c{0.6, true, 0.8};
  const RecognizerOptions o = candidate_options(all, RecognizerOptions{}, c);
  FeatureOptions plain = o.features;
  plain.min_step = 0.0;
  const FeatureWindow w = calibrate_window(all, plain);
  EXPECT_DOUBLE_EQ(o.features.min_step, w.path_length / (4.0 * (w.points - 1)));
  EXPECT_TRUE(o.features.relative_to_start);
  EXPECT_EQ(o.decision.min_progress, 0.8);
  EXPECT_FALSE(o.search);
}

TEST(RecogniseOptionSearch, TrainingWithSearchIsTrainingWithTheChosenSettingsAndKeepsTheReason) {
  const auto tasks = shared_start_tasks(7);
  RecognizerOptions s;
  s.search = true;
  RecognizerTrainReport rep;
  const TaskRecognizer searched = train_task_recognizer(tasks, s, &rep);
  OptionSearchReport srep;
  const RecognizerOptions chosen = search_recognizer_options(tasks, RecognizerOptions{}, default_search_grid(), &srep);
  const TaskRecognizer plain = train_task_recognizer(tasks, chosen);
  EXPECT_EQ(searched.window().path_length, plain.window().path_length);
  EXPECT_EQ(searched.window().min_step, plain.window().min_step);
  EXPECT_EQ(searched.rule().min_progress, plain.rule().min_progress);
  EXPECT_EQ(searched.selection(), srep.summary());
  EXPECT_EQ(rep.selection, srep.summary());
  EXPECT_NE(searched.selection().find("leave-one-out over the 10 training streams"), std::string::npos)
      << searched.selection();
  EXPECT_TRUE(plain.selection().empty());
  // The reason survives the JSON round trip; a file without one still loads.
  const nlohmann::json j = searched;
  EXPECT_EQ(recognizer_from_json(j).selection(), searched.selection());
  nlohmann::json k = j;
  k.erase("selection");
  EXPECT_TRUE(recognizer_from_json(k).selection().empty());
  k["selection"] = 3;
  EXPECT_THROW(recognizer_from_json(k), tandem::Error);
}
