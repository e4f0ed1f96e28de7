// A JSON number too large for a double (1E999) makes nlohmann::json's parser throw out_of_range,
// not parse_error: the model-file and manifest loaders must still answer with a tandem::Error
// naming the file (found by test/fuzz/model_file; before the fix it escaped as an
// nlohmann exception).
#include <gtest/gtest.h>

#include <string>

#include "tandem/core/error.hpp"
#include "tandem/io/manifest.hpp"
#include "tandem/model/bundle.hpp"
#include "test_util.hpp"

namespace {
std::string error_of(void (*load)(const std::string&), const std::string& path) {
  try {
    load(path);
  } catch (const tandem::Error& e) {
    return e.what();
  } catch (...) {
    return "<not a tandem::Error>";
  }
  return "";
}
}  // namespace

TEST(JsonNumberOverflow, ModelFileAndManifestAnswerWithTandemErrors) {
  tandem::test::TempFile model("model.json", "{\"format\": \"tandem-model\", \"period_s\": 4E7766}");
  const std::string e1 = error_of([](const std::string& p) { (void)tandem::model::load_bundle(p); }, model.path());
  EXPECT_NE(e1.find("not valid JSON"), std::string::npos) << e1;
  EXPECT_NE(e1.find(model.path()), std::string::npos) << e1;
  tandem::test::TempFile manifest("manifest.json", "{\"sampling_period\": -1e400}");
  const std::string e2 = error_of([](const std::string& p) { (void)tandem::io::load_manifest(p); }, manifest.path());
  EXPECT_NE(e2.find("not valid JSON"), std::string::npos) << e2;
}
