#pragma once
// A model file for the C API's recognizer tests: the small model (model_fixture.hpp) with a task
// recognizer trained on the shipped synthetic hand-over (handover_recognizer_fixture.hpp),
// saved, and the recognizer read back from the file as the C API reads it; CApiRecognizerModel
// also loads it through the C API.
#include <memory>
#include <string>

#include "../model/model_fixture.hpp"
#include "../recognise/handover_recognizer_fixture.hpp"
#include "tandem/recognise/bundle_recognizer.hpp"
#include "tandem/recognise/model_file.hpp"
#include "tandem/tandem.h"

namespace tandem::test {

/// Writes the model file to `path` and returns its recognizer as load_model() reads it (null if
/// training gave none).
inline std::shared_ptr<const recognise::TaskRecognizer> save_small_model_with_recognizer(const std::string& path) {
  const io::Manifest man = io::load_manifest(synthetic_manifest());
  recognise::ModelFile file{small_bundle(), nullptr};
  file.recognizer = recognise::train_recognizer(man, file.bundle, handover_recognizer_options());
  if (!file.recognizer) return nullptr;
  recognise::save_model(file, path);
  return recognise::load_model(path).recognizer;
}

/// That model file in a temporary folder, its recognizer read back (C++), the shipped manifest
/// whose demonstrations the tests run, and the file loaded through the C API (`model`, null when
/// the recognizer or the load failed: tandem_last_error() says why). Destroys `model` unless a
/// test took it (set it to nullptr).
struct CApiRecognizerModel {
  TempFile file;
  std::shared_ptr<const recognise::TaskRecognizer> recognizer;
  io::Manifest manifest;
  tandem_model* model = nullptr;

  explicit CApiRecognizerModel(const std::string& name)
      : file(name, ""),
        recognizer(save_small_model_with_recognizer(file.path())),
        manifest(io::load_manifest(synthetic_manifest())) {
    if (recognizer && tandem_model_load(file.path().c_str(), &model) != TANDEM_OK) model = nullptr;
  }
  ~CApiRecognizerModel() { tandem_model_destroy(model); }
  CApiRecognizerModel(const CApiRecognizerModel&) = delete;
  CApiRecognizerModel& operator=(const CApiRecognizerModel&) = delete;
};

}  // namespace tandem::test
