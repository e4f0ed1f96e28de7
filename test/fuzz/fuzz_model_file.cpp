// libFuzzer target: the model-file loader (recognise::load_model: bytes → JSON parse →
// model::bundle_from_json and every check, then the recognizer section parsed and checked
// against the bundle), fed arbitrary bytes through an in-memory file.
// Properties: no crash, no hang; a rejected file ends as one tandem::Error (nothing else
// escapes); an accepted model passes Bundle::check() and survives save → load unchanged in
// its JSON form.
#include <nlohmann/json.hpp>

#include "fuzz_util.hpp"
#include "tandem/core/error.hpp"
#include "tandem/recognise/model_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  tandem::fuzz::MemFile file(data, size);
  tandem::recognise::ModelFile m;
  try {
    m = tandem::recognise::load_model(file.path());
  } catch (const tandem::Error&) {
    return 0;  // rejected with a message: the expected outcome for almost every input
  }
  m.bundle.check();
  const nlohmann::json j = tandem::recognise::model_to_json(m);
  const tandem::recognise::ModelFile again = tandem::recognise::model_from_json(j);
  TANDEM_FUZZ_CHECK(tandem::recognise::model_to_json(again) == j);
  return 0;
}
