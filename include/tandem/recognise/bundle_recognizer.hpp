#pragma once
/// @file
/// The task recognizer of a model bundle (docs/recognition.md, "In the model bundle"): training
/// it from a training manifest's human demonstrations, and checking one against the bundle's
/// tasks. A model file holds it in its "recognizer" section (recognise/model_file.hpp).
///
/// Rule: a bundle with two or more tasks may carry a recognizer whose tasks are exactly the
/// bundle's task labels, in the bundle's order (so a task index means the same task in the
/// recognizer, the filter models, joint_target_t.task_id and task_belief_t), and whose
/// observation channels are the bundle's human DoFs. A one-task bundle has nothing to tell
/// apart and carries none (the section is null).

#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tandem/core/json_reader.hpp"
#include "tandem/io/manifest.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/recognise/task_recognizer.hpp"

namespace tandem::recognise {

/// The human observation streams of every task of a manifest (the columns of its "human"
/// part), one TaskData per task in manifest order, named by the task labels. Throws
/// tandem::Error naming the file when a demonstration cannot be loaded.
std::vector<TaskData> manifest_task_data(const io::Manifest& manifest);

/// Trains the one-vs-rest recognizer (train_task_recognizer) over the manifest's tasks, with
/// the human observations as the features' input, for `bundle` (ModelFile::recognizer). With
/// one task there is nothing to recognise: returns null (and a default report).
/// Throws tandem::Error when the manifest's task labels (in order) or human DoF count are not
/// the bundle's, the options are invalid, or training fails.
/// Cost: that of train_task_recognizer (O(C·N³) per evidence evaluation, N = all streams).
std::shared_ptr<const TaskRecognizer> train_recognizer(const io::Manifest& manifest,
                                                       const model::Bundle& bundle,
                                                       const RecognizerOptions& options = {},
                                                       RecognizerTrainReport* report = nullptr);

/// Checks that `r` is a recognizer of the bundle with these task labels and observation
/// channels: its task names equal `labels` in order and its channel count equals `obs_dim`.
/// Throws tandem::Error with the first reason.
void check_fits(const TaskRecognizer& r, const std::vector<std::string>& labels, int obs_dim);

/// Reads a model file's recognizer section `j` (an object) and checks it against the bundle:
/// it parses and validates (recognizer_from_json: every field, no unknown ones, the stored
/// posterior), then check_fits(). Throws tandem::Error with the first reason.
TaskRecognizer checked_recognizer(const nlohmann::json& j, const std::vector<std::string>& labels,
                                  int obs_dim);
/// The same at a reader's position (bundle_from_json's "recognizer" slot): errors read
/// "model file: recognizer[.<field>]: <reason>".
TaskRecognizer checked_recognizer(const JsonReader& r, const std::vector<std::string>& labels, int obs_dim);

/// The bundle's task labels in order.
std::vector<std::string> task_labels(const model::Bundle& bundle);

}  // namespace tandem::recognise
