#include "tandem/recognise/model_file.hpp"

#include "tandem/core/error.hpp"
#include "tandem/model/bundle_json.hpp"
#include "tandem/recognise/bundle_recognizer.hpp"
#include "tandem/recognise/recognizer_json.hpp"

namespace tandem::recognise {

nlohmann::json model_to_json(const ModelFile& m) {
  return model::bundle_to_json(m.bundle, m.recognizer ? nlohmann::json(*m.recognizer) : nlohmann::json());
}

ModelFile model_from_json(const JsonReader& r) {
  ModelFile m{model::bundle_from_json(r), nullptr};
  const JsonReader section = r["recognizer"];
  if (!section.is_null())
    m.recognizer = std::make_shared<const TaskRecognizer>(
        checked_recognizer(section, task_labels(m.bundle), m.bundle.obs_dim()));
  return m;
}

ModelFile model_from_json(const nlohmann::json& j) { return model_from_json(JsonReader(j, "model file")); }

void save_model(const ModelFile& m, const std::string& path) {
  if (m.recognizer) check_fits(*m.recognizer, task_labels(m.bundle), m.bundle.obs_dim());
  model::write_model_json(model_to_json(m), path);
}

ModelFile load_model(const std::string& path) {
  const nlohmann::json j = read_json_file(path, "model file");
  return model_from_json(JsonReader(j, "model file", path));
}

}  // namespace tandem::recognise
