// tandem_model_load + tandem_model_filter give the same filter steps as the C++ model stage,
// bit for bit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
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
    const int D = b.layout.dim(), F = b.obs_dim();
    Eigen::MatrixXd obs(12, F);
    for (int k = 0; k < 12; ++k) obs.row(k) << 0.95 - 0.04 * k, -0.3 + 0.005 * k, 0.1 + 0.01 * k;
    const RowMajor Sp = 1e-6 * RowMajor::Identity(F, F);
    // The C API's model filter runs tandemd's gate (the model's period): so does this reference.
    const auto cpp = tandem::model::filter_sequence(task, obs, Sp, task.gate(b.period));
    Eigen::VectorXd m(D);
    RowMajor P(D, D);
    for (int k = 1; k < 12; ++k) {
      const Eigen::VectorXd pi = obs.row(k).transpose();
      const int st = tandem_filter_step(flt, pi.data(), Sp.data(), m.data(), P.data());
      ASSERT_EQ(st, cpp.status[static_cast<size_t>(k)] == 0 ? TANDEM_OK : TANDEM_GATED) << tandem_last_error();
      const Eigen::VectorXd ref = cpp.mean.row(k).transpose();
      EXPECT_EQ(std::memcmp(m.data(), ref.data(), sizeof(double) * static_cast<size_t>(D)), 0) << "step " << k;
      for (int d = 0; d < D; ++d) EXPECT_EQ(std::sqrt(P(d, d)), cpp.sd(k, d));
    }
    tandem_filter_destroy(flt);
  }
  tandem_model_destroy(model);
}

// tandem_model_recognize(_ex) gives the C++ recognizer's probabilities, distribution, window
// fill and decision, bit for bit, on every demonstration of both tasks, whole and cut to its
// first 30 %; a one-task model has no recognizer and says so.
#include "recognizer_model_fixture.hpp"
#include "tandem/recognise/bundle_recognizer.hpp"
#include "tandem/recognise/novelty_monitor.hpp"
#include "tandem/recognise/recognizer_json.hpp"

TEST(CApi, ModelRecognizeEqualsTheCppRecognizer) {
  // The C++ recognizer as the C API has it: read from the file.
  const tandem::test::CApiRecognizerModel fx("m.json");
  ASSERT_TRUE(fx.recognizer);
  ASSERT_NE(fx.model, nullptr) << tandem_last_error();
  const tandem::recognise::TaskRecognizer& rec = *fx.recognizer;
  const tandem::io::Manifest& man = fx.manifest;
  tandem_model* model = fx.model;
  int has = 0, compared = 0, decided_right = 0;
  ASSERT_EQ(tandem_model_has_recognizer(model, &has), TANDEM_OK);
  EXPECT_EQ(has, 1);
  for (int t = 0; t < 2; ++t)
    for (const auto& d : tandem::io::load_task(man, t).human)
      for (const double part : {1.0, 0.3}) {
        const Eigen::Index n = std::max<Eigen::Index>(2, static_cast<Eigen::Index>(part * static_cast<double>(d.samples())));
        const Eigen::MatrixXd Y = d.position.topRows(n);
        const RowMajor Yr = Y;
        const tandem::recognise::RecognizerWorkspace ws = tandem::recognise::recognise_stream(rec, Y);
        double probs[2], norm[2], progress = -1;
        int decision = -5;
        ASSERT_EQ(tandem_model_recognize_ex(model, Yr.data(), static_cast<int>(n), probs, norm, &progress, &decision),
                  TANDEM_OK)
            << tandem_last_error();
        for (int c = 0; c < 2; ++c) {
          EXPECT_EQ(probs[c], ws.probability(c));
          EXPECT_EQ(norm[c], ws.distribution(c));
        }
        EXPECT_EQ(progress, ws.tracker.progress(rec.window()));
        EXPECT_EQ(decision, ws.decision);
        double p2[2];
        int d2 = -5;
        ASSERT_EQ(tandem_model_recognize(model, Yr.data(), static_cast<int>(n), p2, &d2), TANDEM_OK);
        EXPECT_EQ(std::memcmp(p2, probs, sizeof probs), 0);
        EXPECT_EQ(d2, decision);
        ++compared;
        decided_right += part == 1.0 && decision == t;
      }
  EXPECT_EQ(compared, 32);
  // Training streams, whole: each its own task but handover_mid_02, whose later window (its own
  // start-relative frame) calls it low (docs/recognition.md "A later window"; fx destroys its model).
  EXPECT_GE(decided_right, 15);

  // One task: no recognizer.
  tandem::model::Bundle one = tandem::test::small_bundle();
  one.tasks.resize(1);
  tandem::test::TempFile g("one.json", "");
  tandem::model::save_bundle(one, g.path());
  ASSERT_EQ(tandem_model_load(g.path().c_str(), &model), TANDEM_OK) << tandem_last_error();
  ASSERT_EQ(tandem_model_has_recognizer(model, &has), TANDEM_OK);
  EXPECT_EQ(has, 0);
  const double w[6] = {0, 0, 0, 1, 1, 1};
  double p[1] = {-7};
  int dec = -5;
  EXPECT_EQ(tandem_model_recognize(model, w, 2, p, &dec), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_NE(std::string(tandem_last_error()).find("no task recognizer (it has one task)"), std::string::npos)
      << tandem_last_error();
  EXPECT_EQ(p[0], -7.0);
  EXPECT_EQ(dec, -5);
  tandem_model_destroy(model);
}

// tandem_model_recognize_novelty is `tandem recognize`'s outcome (recognise::novelty_stream) on
// the same samples: on the shipped hand-overs, and on stepping back (the hand's x mirrored about
// its start). The model's recognizer here is the loop tests' (start-relative features, trained on
// generated hand-overs): its classifiers assign stepping back to a task, and the novelty test
// keeps it unknown. Bad periods and a NULL window are refused and change nothing.
TEST(CApi, ModelRecognizeNoveltyIsTandemRecognizes) {
  const tandem::model::Bundle& bundle = tandem::test::small_bundle();
  tandem::recognise::ModelFile file{bundle, nullptr};
  file.recognizer = std::make_shared<const tandem::recognise::TaskRecognizer>(tandem::recognise::checked_recognizer(
      nlohmann::json(tandem::recognise::train_task_recognizer(tandem::test::generated_handover_humans(),
                                                              tandem::test::handover_recognizer_options())),
      tandem::recognise::task_labels(bundle), bundle.obs_dim()));
  tandem::test::TempFile f("novelty.json", "");
  tandem::recognise::save_model(file, f.path());
  tandem_model* model = nullptr;
  ASSERT_EQ(tandem_model_load(f.path().c_str(), &model), TANDEM_OK) << tandem_last_error();
  const tandem::recognise::ModelFile loaded = tandem::recognise::load_model(f.path());  // as the C API reads it
  ASSERT_TRUE(loaded.recognizer);
  const tandem::recognise::TaskRecognizer& rec = *loaded.recognizer;
  const tandem::io::Manifest man = tandem::io::load_manifest(tandem::test::synthetic_manifest());
  int novel_right = 0, vetoed = 0;
  for (int t = 0; t < 2; ++t)
    for (const auto& d : tandem::io::load_task(man, t).human)
      for (bool back : {false, true}) {
        tandem::io::Demonstration s = d;
        if (back) s.position.col(0) = 2.0 * s.position(0, 0) - s.position.col(0).array();
        const RowMajor Yr = s.position;
        const int n = s.samples();
        s.time = Eigen::VectorXd::LinSpaced(n, 0.0, bundle.period * (n - 1));
        const tandem::recognise::NoveltyTrace ref = tandem::recognise::novelty_stream(bundle, rec, s);
        int decision = -5;
        double nov[2] = {-1, -1};
        ASSERT_EQ(tandem_model_recognize_novelty(model, Yr.data(), n, bundle.period, &decision, nov), TANDEM_OK)
            << tandem_last_error();
        EXPECT_EQ(decision, ref.decision(n - 1));
        for (int c = 0; c < 2; ++c) EXPECT_EQ(nov[c], ref.average(n - 1, c));
        novel_right += !back && decision == t;
        vetoed += back && (ref.classifier.array() >= 0).any() && decision == -1;
      }
  std::printf("C API with the novelty test: %d / 16 hand-overs decided right, %d of 16 stepping back assigned by "
              "the classifiers and kept unknown\n", novel_right, vetoed);
  EXPECT_GE(novel_right, 15);
  EXPECT_GE(vetoed, 3) << "the classifiers alone should assign a task to some stepping back";
  const double w[6] = {0.4, -0.2, 0.3, 0.41, -0.2, 0.3};
  int dn = -5;
  double nv[2] = {-1, -1};
  for (double bad : {0.0, -0.05, 61.0, std::nan("")}) {
    EXPECT_EQ(tandem_model_recognize_novelty(model, w, 2, bad, &dn, nv), TANDEM_E_INVALID_ARGUMENT) << bad;
    EXPECT_NE(std::string(tandem_last_error()).find("period_s must be in (0, 60]"), std::string::npos);
  }
  EXPECT_EQ(tandem_model_recognize_novelty(model, nullptr, 2, 0.05, &dn, nv), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(tandem_model_recognize_novelty(model, w, 1, 0.05, &dn, nv), TANDEM_E_INVALID_ARGUMENT);
  EXPECT_EQ(dn, -5);
  EXPECT_EQ(nv[0], -1.0);
  tandem_model_destroy(model);
}
