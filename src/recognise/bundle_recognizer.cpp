#include "tandem/recognise/bundle_recognizer.hpp"

#include "tandem/core/error.hpp"
#include "tandem/recognise/recognizer_json.hpp"

namespace tandem::recognise {
namespace {

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return "[" + s + "]";
}

}  // namespace

std::vector<std::string> task_labels(const model::Bundle& bundle) {
  std::vector<std::string> labels;
  for (const auto& t : bundle.tasks) labels.push_back(t.label);
  return labels;
}

std::vector<TaskData> manifest_task_data(const io::Manifest& manifest) {
  std::vector<TaskData> tasks;
  for (size_t t = 0; t < manifest.tasks.size(); ++t)
    tasks.push_back({manifest.tasks[t].label, io::load_task(manifest, static_cast<int>(t)).human});
  return tasks;
}

std::shared_ptr<const TaskRecognizer> train_recognizer(const io::Manifest& manifest,
                                                       const model::Bundle& bundle,
                                                       const RecognizerOptions& options,
                                                       RecognizerTrainReport* report) {
  std::vector<std::string> labels;
  for (const auto& t : manifest.tasks) labels.push_back(t.label);
  require(labels == task_labels(bundle),
          "recognizer training: the manifest's tasks " + joined(labels) +
              " are not the model's tasks " + joined(task_labels(bundle)) + " (same order)");
  require(static_cast<int>(manifest.human_columns.size()) == bundle.obs_dim(),
          "recognizer training: the manifest has " + std::to_string(manifest.human_columns.size()) +
              " human columns, the model observes " + std::to_string(bundle.obs_dim()));
  if (labels.size() < 2) {
    if (report) *report = RecognizerTrainReport{};
    return nullptr;
  }
  return std::make_shared<const TaskRecognizer>(
      train_task_recognizer(manifest_task_data(manifest), options, report));
}

void check_fits(const TaskRecognizer& r, const std::vector<std::string>& labels, int obs_dim) {
  require(r.task_names() == labels, "the recognizer's tasks " + joined(r.task_names()) +
                                        " are not the model's tasks " + joined(labels) +
                                        " (same names, same order)");
  require(r.window().channels == obs_dim,
          "the recognizer reads " + std::to_string(r.window().channels) +
              " observation channels, the model observes " + std::to_string(obs_dim));
}

TaskRecognizer checked_recognizer(const nlohmann::json& j, const std::vector<std::string>& labels,
                                  int obs_dim) {
  return checked_recognizer(JsonReader(j, "recognizer"), labels, obs_dim);
}

TaskRecognizer checked_recognizer(const JsonReader& at, const std::vector<std::string>& labels, int obs_dim) {
  TaskRecognizer r = recognizer_from_json(at);
  try {
    check_fits(r, labels, obs_dim);
  } catch (const Error& e) {
    at.fail(e.what());
  }
  return r;
}

}  // namespace tandem::recognise
