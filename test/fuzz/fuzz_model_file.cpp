// libFuzzer target: the model-file loader (model::load_bundle: bytes → JSON parse →
// bundle_from_json and every check), fed arbitrary bytes through an in-memory file.
// Properties: no crash, no hang; a rejected file ends as one tandem::Error (nothing else
// escapes); an accepted bundle passes Bundle::check() and survives save → load unchanged in
// its JSON form.
#include <nlohmann/json.hpp>

#include "fuzz_util.hpp"
#include "tandem/core/error.hpp"
#include "tandem/model/bundle.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  tandem::fuzz::MemFile file(data, size);
  tandem::model::Bundle b;
  try {
    b = tandem::model::load_bundle(file.path());
  } catch (const tandem::Error&) {
    return 0;  // rejected with a message: the expected outcome for almost every input
  }
  b.check();
  const nlohmann::json j = tandem::model::bundle_to_json(b);
  const tandem::model::Bundle again = tandem::model::bundle_from_json(j);
  TANDEM_FUZZ_CHECK(tandem::model::bundle_to_json(again) == j);
  return 0;
}
