// The recognizer's later window (RecognizerOptions::later_offset, docs/recognition.md "A later
// window"): on two tasks that share the first 30 % of their motion, a first window that ends
// inside the shared part cannot tell them apart and a later one can; the later window starts at
// the sample the path written out here says, its training rows are the features of the streams
// from that sample on, its rule decides once it is min_progress full, the outcome is its decision
// where the first window has none or once it is complete, and the file keeps all of it.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "tandem/core/error.hpp"
#include "tandem/recognise/recognizer_json.hpp"
#include "tandem/recognise/task_recognizer.hpp"
#include "shared_start_fixture.hpp"

using namespace tandem::recognise;
using tandem::io::Demonstration;

namespace {

// Both tasks rise along +c for the first 30 % of the time, then "x" goes along +x and "y" along
// +y; durations 1.5–2.3 s at 20 Hz, the turn and a drift vary a little.
std::vector<TaskData> shared_start_tasks(unsigned seed, int per_task) {
  return tandem::test::shared_start_tasks(seed, per_task, 0.3, 0.01, 2, 0.01);
}

RecognizerOptions short_window() {
  RecognizerOptions o;
  o.features.length = 0.3;  // ends inside the shared rise
  o.features.points = 6;
  o.later_offset = 0.0;  // no later window unless the test adds one
  o.decision.min_progress = 0.8;  // a window half full still looks like the shared rise
  return o;
}

// Where the later window starts, written out: the first sample k0 whose path from the start (no
// dead band) reaches `offset`, and the stream from there: the point of the path at the offset
// (linear between samples k0 − 1 and k0) unless it is sample k0 itself, then samples k0, k0 + 1, …
struct Start {
  Eigen::Index k0 = -1;
  bool point = false;
  Eigen::MatrixXd stream;
};
Start later_start(const Eigen::MatrixXd& P, double offset) {
  Start st;
  double s = 0.0;
  for (Eigen::Index k = 1; k < P.rows(); ++k) {
    const double seg = (P.row(k) - P.row(k - 1)).norm();
    if (s + seg >= offset) {
      const double lambda = (offset - s) / seg;
      st.k0 = k;
      st.point = lambda < 1.0;
      const Eigen::Index T = P.rows() - k;
      st.stream.resize(T + (st.point ? 1 : 0), P.cols());
      st.stream.bottomRows(T) = P.bottomRows(T);
      if (st.point) st.stream.row(0) = P.row(k - 1) + lambda * (P.row(k) - P.row(k - 1));
      return st;
    }
    s += seg;
  }
  return st;
}

}  // namespace

TEST(RecogniseLaterWindow, DecidesWhereTheFirstWindowCannotAndStartsWhereThePathSays) {
  const auto train = shared_start_tasks(3, 6);
  const TaskRecognizer plain = train_task_recognizer(train, short_window());
  RecognizerOptions o = short_window();
  o.later_offset = 1.0;  // from where the first window ends (the edge of the range)
  const TaskRecognizer m = train_task_recognizer(train, o);
  ASSERT_FALSE(plain.has_later());
  ASSERT_TRUE(m.has_later());
  const LaterWindow& lw = m.later();
  EXPECT_DOUBLE_EQ(lw.offset, m.window().path_length);
  EXPECT_EQ(m.training_features(), plain.training_features());  // the first window as without the option

  // The later window's training rows: the features of each stream from its start sample on.
  int row = 0;
  for (size_t c = 0; c < train.size(); ++c)
    for (const Demonstration& d : train[c].demos) {
      const Start st = later_start(d.position, lw.offset);
      ASSERT_GT(st.k0, 0);
      ASSERT_LT((lw.classifiers.front().inputs().row(row).transpose() - stream_features(lw.window, st.stream)).norm(),
                1e-12);
      EXPECT_EQ(lw.train_task(row), static_cast<int>(c));
      ++row;
    }
  EXPECT_EQ(row, lw.classifiers.front().n());

  const nlohmann::json j = m;
  const TaskRecognizer back = recognizer_from_json(nlohmann::json::parse(j.dump()));
  ASSERT_TRUE(back.has_later());
  int plain_right = 0, later_right = 0, streams = 0, later_steps = 0;
  for (const auto& t : shared_start_tasks(11, 5))
    for (const Demonstration& d : t.demos) {
      const int truth = m.task_index(t.name);
      RecognizerWorkspace ws(m), wb(back), wp(plain);
      const Start st = later_start(d.position, lw.offset);
      const Eigen::Index k0 = st.k0;
      ASSERT_GT(k0, 0);
      int changes = 0, previous = kUnknownTask;
      bool wrong = false;
      for (Eigen::Index k = 0; k < d.position.rows(); ++k) {
        const Eigen::VectorXd y = d.position.row(k).transpose();
        const bool later_was_complete = ws.later_tracker.complete();
        const int later_samples = ws.later_tracker.samples();
        const ObserveResult r = observe(m, ws, y);
        observe(back, wb, y);
        observe(plain, wp, y);
        // It starts at sample k0 (with the point before it) and counts every sample until it is complete.
        ASSERT_EQ(ws.later_tracker.samples(),
                  later_was_complete ? later_samples : k < k0 ? 0 : k - k0 + 1 + (st.point ? 1 : 0))
            << "step " << k;
        ASSERT_LT((ws.probability - wb.probability).cwiseAbs().maxCoeff(), 1e-12) << "file round trip, step " << k;
        ASSERT_EQ(ws.decision, wb.decision);
        // The first window is the plain recognizer's.
        ASSERT_LT((ws.first_probability - wp.probability).cwiseAbs().maxCoeff(), 1e-15);
        ASSERT_EQ(ws.first_decision, wp.decision);
        // The outcome: the later window's decision where the first has none or once it is complete.
        const bool in_charge = ws.later_decision != kUnknownTask &&
                               (ws.first_decision == kUnknownTask || ws.later_tracker.complete());
        ASSERT_EQ(r.decision, in_charge ? ws.later_decision : ws.first_decision);
        const double lp = ws.later_tracker.progress(lw.window);
        if (k >= k0 && !later_was_complete) {  // its η: its own classifiers on its own features
          GpcWorkspace g(lw.classifiers.front().n());
          for (int c = 0; c < 2; ++c)
            ASSERT_NEAR(ws.later_probability(c),
                        lw.classifiers[static_cast<size_t>(c)].probability(ws.later_tracker.features(), g, m.approx()),
                        1e-14);
        }
        ASSERT_TRUE(!in_charge || (k >= k0 && lp >= m.rule().min_progress)) << "step " << k;
        later_steps += in_charge;
        ASSERT_EQ(ws.probability, in_charge ? ws.later_probability : ws.first_probability) << "step " << k;
        changes += r.decision != previous;
        previous = r.decision;
        wrong = wrong || (r.decision != kUnknownTask && r.decision != truth);
      }
      ++streams;
      plain_right += wp.decision == truth;
      later_right += ws.decision == truth && changes == 1 && !wrong;
      EXPECT_TRUE(ws.tracker.complete() && ws.later_tracker.complete());
    }
  std::printf("later window: plain %d / %d right, with the later window %d / %d decided once and right\n", plain_right,
              streams, later_right, streams);
  EXPECT_GT(later_steps, 0);
  EXPECT_LE(plain_right, streams / 2 + 2);  // the first window ends before the tasks part: about chance
  EXPECT_EQ(later_right, streams);

  // Bad later windows are refused: an offset beyond the first window's path, another channel
  // count, labels that disagree with the rows; in the file too.
  LaterWindow far = lw;
  far.offset = 1.01 * m.window().path_length;
  EXPECT_THROW(m.with_later(far), tandem::Error);
  LaterWindow labels = lw;
  labels.train_task(0) = 1 - labels.train_task(0);
  EXPECT_THROW(m.with_later(labels), tandem::Error);
  nlohmann::json bad = j;
  bad["later"]["offset"] = -1.0;
  EXPECT_THROW(recognizer_from_json(bad), tandem::Error);
  bad = j;
  bad["later"]["features"]["channels"] = 2;
  EXPECT_THROW(recognizer_from_json(bad), tandem::Error);
  bad = j;
  bad["later"]["surprise"] = 1;
  EXPECT_THROW(recognizer_from_json(bad), tandem::Error);
  RecognizerOptions out = o;
  out.later_offset = 1.5;
  EXPECT_THROW(train_task_recognizer(train, out), tandem::Error);
}
