// The bundle itself: task lookup and the consistency check every writer and reader runs. Its
// JSON form: bundle_json_writer.cpp and bundle_json_reader.cpp; the file: bundle_file.cpp.
#include "tandem/model/bundle.hpp"

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "tandem/core/error.hpp"

namespace tandem::model {

// Output names of f: "delta <state>" for an increment, "advance <state>" for an increment beyond
// the rate (filter::Targets::advance), "<state>" for an absolute output.
std::vector<std::string> f_output_names(const std::vector<std::string>& s, const std::vector<filter::Targets>& t) {
  std::vector<std::string> o;
  for (size_t i = 0; i < s.size(); ++i)
    o.push_back(t[i] == filter::Targets::delta ? "delta " + s[i] : t[i] == filter::Targets::advance ? "advance " + s[i] : s[i]);
  return o;
}

const TaskModel& Bundle::task(const std::string& label) const {
  std::string all;
  for (const auto& t : tasks) {
    if (t.label == label) return t;
    all += (all.empty() ? "" : ", ") + t.label;
  }
  throw Error("model has no task '" + label + "' (tasks: " + all + ")");
}

void Bundle::check() const {
  require(!human_dofs.empty() && !robot_dofs.empty(), "model: no human or robot degrees of freedom");
  require(period > 0 && std::isfinite(period), "model: the step period must be > 0");
  require(!tasks.empty(), "model: no task");
  const std::string bad_layout = layout.validate();
  require(bad_layout.empty(), "model: state layout: " + bad_layout);
  require(layout.joints == joints(), "model: the state layout has " + std::to_string(layout.joints) +
                                         " joints, the robot " + std::to_string(joints()));
  const int D = layout.dim(), F = obs_dim();
  std::set<std::string> labels;
  for (const auto& t : tasks) {
    require(!t.label.empty() && labels.insert(t.label).second, "model: task labels must be non-empty and unique");
    require(t.filter != nullptr, "model: task '" + t.label + "' has no filter model");
    require(t.filter->state_dim() == D && t.filter->obs_dim() == F,
            "model: task '" + t.label + "' has other dimensions than the model");
    require(t.style_variance_kept >= 0 && t.style_variance_kept <= 1 + 1e-12,
            "model: task '" + t.label + "': style_variance_kept must be in [0, 1]");
    require(t.initial_mean.size() == D && t.initial_cov.rows() == D && t.initial_cov.cols() == D &&
                t.initial_mean.allFinite() && t.initial_cov.allFinite(),
            "model: task '" + t.label + "': bad initial belief");
    require(t.human_gpmp.size() == human_dofs.size() && t.robot_gpmp.size() == robot_dofs.size(),
            "model: task '" + t.label + "': GPMP hyper-parameters do not match the DoFs");
  }
}

}  // namespace tandem::model
