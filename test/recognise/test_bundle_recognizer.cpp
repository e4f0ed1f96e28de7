// The task recognizer of the model file: trained from the manifest's human demonstrations (the
// same recognizer as train_task_recognizer on those streams), saved and loaded with the bundle
// (recognise::ModelFile, the file's "recognizer" section its JSON form, as before the ModelFile),
// parsed once and checked on load against the bundle's tasks (names and order), unknown fields
// rejected; a one-task bundle has none.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <string>

#include "../model/model_fixture.hpp"
#include "handover_recognizer_fixture.hpp"
#include "tandem/core/error.hpp"
#include "tandem/core/json_reader.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/model/bundle_json.hpp"
#include "tandem/recognise/bundle_recognizer.hpp"
#include "tandem/recognise/model_file.hpp"
#include "tandem/recognise/recognizer_json.hpp"

using namespace tandem;
using namespace tandem::recognise;

namespace {

// The small two-task bundle with a recognizer trained from its manifest (once per process).
const ModelFile& model_with_recognizer() {
  static const ModelFile m{test::small_bundle(),
                           train_recognizer(io::load_manifest(test::synthetic_manifest()), test::small_bundle(),
                                            test::handover_recognizer_options())};
  return m;
}

std::string load_error(const nlohmann::json& j) {
  try {
    model_from_json(j);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(BundleRecognizer, TrainedFromTheManifestSavedAndLoaded) {
  const ModelFile& b = model_with_recognizer();
  ASSERT_TRUE(b.recognizer);
  // The same recognizer as one trained directly on the manifest's human streams.
  const io::Manifest m = io::load_manifest(test::synthetic_manifest());
  const std::vector<TaskData> data = manifest_task_data(m);
  ASSERT_EQ(data.size(), 2u);
  EXPECT_EQ(data[0].name, "handover_mid");
  EXPECT_EQ(data[0].demos.size(), 8u);
  EXPECT_EQ(data[0].demos[0].n_dof(), 3);
  const TaskRecognizer direct = train_task_recognizer(data, test::handover_recognizer_options());
  EXPECT_EQ(nlohmann::json(direct), nlohmann::json(*b.recognizer));
  // The file's "recognizer" section is the recognizer's JSON form (the format old files have).
  EXPECT_EQ(model_to_json(b)["recognizer"], nlohmann::json(direct));

  test::TempFile f("m.json", "");
  save_model(b, f.path());
  const ModelFile loaded = load_model(f.path());
  const std::shared_ptr<const TaskRecognizer> r = loaded.recognizer;
  ASSERT_TRUE(r);
  EXPECT_EQ(r->task_names(), (std::vector<std::string>{"handover_mid", "handover_low"}));
  // Same probabilities from the loaded recognizer as from the trained one, on a training stream.
  const Eigen::MatrixXd& y = data[1].demos[3].position;
  const RecognizerWorkspace a = recognise_stream(direct, y), c = recognise_stream(*r, y);
  for (int t = 0; t < 2; ++t) EXPECT_NEAR(a.probability(t), c.probability(t), 1e-12);
  EXPECT_EQ(c.decision, 1);
  // The file is a fixed point: save(load(file)) == file, byte for byte; its bundle is the one
  // model::load_bundle reads.
  test::TempFile g("m2.json", "");
  save_model(loaded, g.path());
  EXPECT_EQ(test::read_file(f.path()), test::read_file(g.path()));
  EXPECT_EQ(model::bundle_to_json(model::load_bundle(f.path())), model::bundle_to_json(b.bundle));
  std::printf("bundle recognizer: %d streams, window %.3f s nominal = path %.4f m; eta on "
              "handover_low_04 = (%.3f, %.3f), decision %d\n",
              r->classifier(0).n(), r->window().nominal_seconds, r->window().path_length,
              c.probability(0), c.probability(1), c.decision);
}

TEST(BundleRecognizer, OneTaskBundleHasNone) {
  io::Manifest m = io::load_manifest(test::synthetic_manifest());
  model::Bundle b = test::small_bundle();
  m.tasks.resize(1);
  b.tasks.resize(1);
  RecognizerTrainReport report;
  report.incomplete_windows = 7;  // reset
  EXPECT_EQ(train_recognizer(m, b, {}, &report), nullptr);
  EXPECT_EQ(report.incomplete_windows, 0);
  test::TempFile f("one.json", "");
  save_model({b, nullptr}, f.path());
  EXPECT_TRUE(tandem::read_json_file(f.path(), "model file")["recognizer"].is_null());
  EXPECT_EQ(load_model(f.path()).recognizer, nullptr);
}

TEST(BundleRecognizer, ManifestOfOtherTasksIsRefusedAndChangesNothing) {
  io::Manifest m = io::load_manifest(test::synthetic_manifest());
  std::swap(m.tasks[0], m.tasks[1]);
  try {
    train_recognizer(m, test::small_bundle());
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not the model's tasks"), std::string::npos) << e.what();
  }
  // Nor is a recognizer of other tasks saved with the bundle.
  ModelFile other = model_with_recognizer();
  other.bundle.tasks.resize(1);
  test::TempFile f("other.json", "");
  try {
    save_model(other, f.path());
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not the model's tasks [handover_mid]"), std::string::npos) << e.what();
  }
}

TEST(BundleRecognizer, LoadingRejectsTasksOtherThanTheBundles) {
  const nlohmann::json good = model_to_json(model_with_recognizer());
  EXPECT_EQ(load_error(good), "");
  // The two tasks in the other order (a valid recognizer by itself).
  nlohmann::json j = good;
  auto& rec = j["recognizer"];
  std::swap(rec["tasks"][0], rec["tasks"][1]);
  for (nlohmann::json* set : {&rec, rec.contains("later") ? &rec["later"] : nullptr}) {
    if (!set) continue;
    std::swap((*set)["classifiers"][0], (*set)["classifiers"][1]);
    for (auto& t : (*set)["training"]["task"]) t = 1 - t.get<int>();
  }
  EXPECT_NO_THROW(recognizer_from_json(rec));
  std::string e = load_error(j);
  EXPECT_NE(e.find("model file: recognizer: the recognizer's tasks [handover_low, handover_mid] are not the "
                   "model's tasks [handover_mid, handover_low]"),
            std::string::npos)
      << e;
  // A renamed task.
  j = good;
  j["recognizer"]["tasks"][1] = "handover_high";
  j["recognizer"]["classifiers"][1]["task"] = "handover_high";
  if (j["recognizer"].contains("later")) j["recognizer"]["later"]["classifiers"][1]["task"] = "handover_high";
  e = load_error(j);
  EXPECT_NE(e.find("not the model's tasks"), std::string::npos) << e;
  // A recognizer of one task only is not that of this bundle either.
  j = good;
  j["recognizer"]["tasks"].erase(1);
  e = load_error(j);
  EXPECT_NE(e.find("model file: recognizer."), std::string::npos) << e;  // a field inside it
  // Unknown fields are rejected inside the recognizer too.
  j = good;
  j["recognizer"]["features"]["windoow"] = 3;
  e = load_error(j);
  EXPECT_NE(e.find("model file: recognizer.features.windoow: unknown field"), std::string::npos) << e;
  j = good;
  j["recognizer"]["classifiers"][0]["note"] = "x";
  e = load_error(j);
  EXPECT_NE(e.find("model file: recognizer.classifiers[0].note: unknown field"), std::string::npos) << e;
  j = good;
  j["recognizer"] = 5;
  e = load_error(j);
  EXPECT_NE(e.find("recognizer: expected null or an object"), std::string::npos) << e;
}
