#pragma once
/// @file
/// The model file's JSON form (docs/model.md, "Bundle schema"), apart from bundle.hpp so that
/// the headers of the filter's users (the real-time core) do not pull in a JSON parser.
///
/// The "recognizer" section belongs to the recognise stage: the reader here checks only that it
/// is null or an object and hands it out; recognise/model_file.hpp parses it (once, at load)
/// and writes it back. recognise::load_model / save_model read and write a whole model file.

#include <nlohmann/json.hpp>
#include <string>

#include "tandem/core/json_reader.hpp"
#include "tandem/model/bundle.hpp"

namespace tandem::model {

/// JSON form of a bundle (the file content), with `recognizer` as its "recognizer" section
/// (null: no recognizer; else the recognise stage's JSON form of its TaskRecognizer).
nlohmann::json bundle_to_json(const Bundle& b, const nlohmann::json& recognizer = nullptr);

/// Parses and checks a bundle through a reader (core/json_reader.hpp) of a model file; throws
/// tandem::Error("[<file>: ]model file: <field>: <reason>"). The "recognizer" section must be
/// null or an object; it is not parsed here (recognise::model_from_json reads it from the same
/// reader).
Bundle bundle_from_json(const JsonReader& r);
/// The same for JSON from memory: errors read "model file: <field>: <reason>".
Bundle bundle_from_json(const nlohmann::json& j);

/// Writes `j` as a model file (atomically: to "<path>.tmp", then renamed); the same text for the
/// same JSON. Throws tandem::Error on I/O failure.
void write_model_json(const nlohmann::json& j, const std::string& path);

}  // namespace tandem::model
