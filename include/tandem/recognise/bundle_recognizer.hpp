#pragma once
/// @file
/// The task recognizer inside a model bundle (docs/recognition.md, "In the model bundle"):
/// training it from a training manifest's human demonstrations into the bundle's "recognizer"
/// slot, and reading that slot back, checked against the bundle's tasks.
///
/// Rule: a bundle with two or more tasks may carry a recognizer whose tasks are exactly the
/// bundle's task labels, in the bundle's order (so a task index means the same task in the
/// recognizer, the filter models, joint_target_t.task_id and task_belief_t), and whose
/// observation channels are the bundle's human DoFs. A one-task bundle has nothing to tell
/// apart and carries none (the slot is null).

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "tandem/core/json_reader.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/model/manifest.hpp"
#include "tandem/recognise/task_recognizer.hpp"

namespace tandem::recognise {

/// The human observation streams of every task of a manifest (the columns of its "human"
/// part), one TaskData per task in manifest order, named by the task labels. Throws
/// tandem::Error naming the file when a demonstration cannot be loaded.
std::vector<TaskData> manifest_task_data(const model::Manifest& manifest);

/// Trains the one-vs-rest recognizer (train_task_recognizer) over the manifest's tasks, with
/// the human observations as the features' input, and stores its JSON in `bundle.recognizer`.
/// With one task there is nothing to recognise: `bundle.recognizer` becomes null and the
/// function returns false. Returns true when a recognizer was stored.
/// Throws tandem::Error, leaving `bundle` unchanged, when the manifest's task labels (in order)
/// or human DoF count are not the bundle's, the options are invalid, or training fails.
/// Cost: that of train_task_recognizer (O(C·N³) per evidence evaluation, N = all streams).
bool train_recognizer(const model::Manifest& manifest, model::Bundle& bundle,
                      const RecognizerOptions& options = {},
                      RecognizerTrainReport* report = nullptr);

/// Reads a bundle's recognizer slot `j` (an object) and checks it against the bundle: it
/// parses and validates (recognizer_from_json: every field, no unknown ones, the stored
/// posterior), its task names equal `labels` in order, and its channel count equals
/// `obs_dim`. Throws tandem::Error with the first reason.
TaskRecognizer checked_recognizer(const nlohmann::json& j, const std::vector<std::string>& labels,
                                  int obs_dim);
/// The same at a reader's position (bundle_from_json's "recognizer" slot): errors read
/// "model file: recognizer[.<field>]: <reason>".
TaskRecognizer checked_recognizer(const JsonReader& r, const std::vector<std::string>& labels, int obs_dim);

/// The bundle's recognizer, or std::nullopt when its slot is null (one task, or trained
/// without one). Throws as checked_recognizer.
std::optional<TaskRecognizer> bundle_recognizer(const model::Bundle& bundle);

/// The bundle's task labels in order.
std::vector<std::string> task_labels(const model::Bundle& bundle);

}  // namespace tandem::recognise
