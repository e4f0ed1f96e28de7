#pragma once
/// @file
/// JSON form of a TaskRecognizer (nlohmann::json), for embedding in the model bundle file.
///
/// Schema (docs/recognition.md §"JSON"): an object with
///   "format": "tandem.task_recognizer", "version": 1,
///   "tasks": [names…],
///   "features": {channels, points, path_length, relative_to_start, min_step, unit
///                ("seconds"|"fraction"), length, path_quantile, nominal_seconds, typical_duration},
///   "decision": {threshold, release, min_progress},
///   "probability_approx": "mackay"|"probit",
///   "training": {"features": N rows of M·F numbers, "task": N task indices},
///   "classifiers": one per task, in task order: {"task": name, "log_ell": [M·F], "log_sf",
///                  "mode": [N] (φ̂), "chol_b": N rows, row i holding L_i0..L_ii (the lower
///                  Cholesky factor of B = I + W^½KW^½), "log_evidence"};
///   optional "selection": the settings search's reason (text);
///   optional "partial": {"training", "classifiers"} as above, the partly filled windows' set;
///   optional "later": {"offset" (path before it starts), "features" (its window, as above),
///                      "training", "classifiers"}, the second window (LaterWindow).
///
/// Loading validates everything (core/json_reader.hpp: no unknown field, every type, finite
/// numbers) and throws tandem::Error with one clear reason, "recognizer: <field>: <reason>"
/// (inside a model file "model file: recognizer.<field>: <reason>"): a missing or mistyped
/// field, a non-finite number, sizes that disagree, an unknown format/version/enum, or a stored
/// mode / factor that disagrees with the one recomputed from the stored training data and
/// hyper-parameters (so a bundle cannot carry a posterior that its own data do not give).

#include <nlohmann/json.hpp>

#include "tandem/core/json_reader.hpp"
#include "tandem/recognise/task_recognizer.hpp"

namespace tandem::recognise {

inline constexpr const char* kRecognizerFormat = "tandem.task_recognizer";
inline constexpr int kRecognizerVersion = 1;

/// Writes the recognizer (ADL hook: `nlohmann::json j = recognizer;`).
void to_json(nlohmann::json& j, const TaskRecognizer& model);

/// Reads and validates a recognizer. Throws tandem::Error ("recognizer: <field>: <reason>").
TaskRecognizer recognizer_from_json(const nlohmann::json& j);
/// The same at a reader's position (the "recognizer" slot of a model file): errors carry the
/// reader's document and path.
TaskRecognizer recognizer_from_json(const JsonReader& r);

}  // namespace tandem::recognise

namespace nlohmann {
/// Lets `j.get<tandem::recognise::TaskRecognizer>()` work (the type has no default constructor).
template <>
struct adl_serializer<tandem::recognise::TaskRecognizer> {
  static tandem::recognise::TaskRecognizer from_json(const json& j) {
    return tandem::recognise::recognizer_from_json(j);
  }
  static void to_json(json& j, const tandem::recognise::TaskRecognizer& m) {
    tandem::recognise::to_json(j, m);
  }
};
}  // namespace nlohmann
