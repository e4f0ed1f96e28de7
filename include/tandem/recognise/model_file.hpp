#pragma once
/// @file
/// A whole model file (docs/model.md): the model bundle and its task recognizer, each parsed
/// and checked once, at load. The file's format is the bundle's (model/bundle_json.hpp) with
/// the recognizer's JSON form (recognise/recognizer_json.hpp) as its "recognizer" section, null
/// when it has none.
///
/// The daemon, the C API and the CLI load a model file with load_model() and use the parsed
/// recognizer it holds; model::load_bundle() reads the bundle alone (it checks only that the
/// recognizer section is null or an object).

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "tandem/core/json_reader.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/recognise/task_recognizer.hpp"

namespace tandem::recognise {

/// A model file's content.
struct ModelFile {
  model::Bundle bundle;
  /// The task recognizer, checked against the bundle (bundle_recognizer.hpp's rule: the
  /// bundle's task labels in order, its observation channels); null when the file has none
  /// (one task, or trained with --no-recognizer).
  std::shared_ptr<const TaskRecognizer> recognizer;
};

/// The file's JSON: the bundle with the recognizer as its "recognizer" section (null: none).
nlohmann::json model_to_json(const ModelFile& m);

/// Parses and checks a model file's JSON: the bundle (model::bundle_from_json) and the
/// recognizer section (recognizer_from_json, then checked against the bundle's tasks and
/// observation channels) through a reader of the file (core/json_reader.hpp). Throws
/// tandem::Error("[<file>: ]model file: <field>: <reason>"), the recognizer's fields as
/// "recognizer.<field>".
ModelFile model_from_json(const JsonReader& r);
/// The same for JSON from memory: errors read "model file: <field>: <reason>".
ModelFile model_from_json(const nlohmann::json& j);

/// Writes the model file (atomically). Throws tandem::Error on I/O failure or when the
/// recognizer does not fit the bundle.
void save_model(const ModelFile& m, const std::string& path);

/// Reads and checks a model file; throws tandem::Error naming the file and the reason.
ModelFile load_model(const std::string& path);

}  // namespace tandem::recognise
