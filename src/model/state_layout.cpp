#include "tandem/model/state_layout.hpp"

#include "tandem/core/error.hpp"

namespace tandem::model {
namespace {

void check_joint(const StateLayout& l, int j) {
  require(j >= 0 && j < l.joints,
          "state layout: joint " + std::to_string(j) + " is not in 0.." + std::to_string(l.joints - 1));
}

}  // namespace

int StateLayout::joint_dims() const { return velocities ? 2 * joints : joints; }

int StateLayout::dim() const { return joint_dims() + (phase ? 1 : 0) + (rate ? 1 : 0) + style; }

int StateLayout::joint_index(int j) const {
  check_joint(*this, j);
  return j;
}

int StateLayout::velocity_index(int j) const {
  check_joint(*this, j);
  return velocities ? joints + j : -1;
}

int StateLayout::phase_index() const { return phase ? joint_dims() : -1; }

int StateLayout::rate_index() const { return rate ? joint_dims() + 1 : -1; }

std::pair<int, int> StateLayout::style_range() const { return {dim() - style, style}; }

std::vector<std::string> StateLayout::names(const std::vector<std::string>& joint_names) const {
  require(static_cast<int>(joint_names.size()) == joints,
          "state layout: " + std::to_string(joint_names.size()) + " joint names for " + std::to_string(joints) +
              " joints");
  std::vector<std::string> n = joint_names;
  if (velocities)
    for (const auto& j : joint_names) n.push_back(j + "/velocity");
  if (phase) n.push_back("phase");
  if (rate) n.push_back("phase_rate");
  for (int l = 1; l <= style; ++l) n.push_back("style_" + std::to_string(l));
  return n;
}

std::string StateLayout::describe() const {
  return std::string(velocities ? "positions+velocities" : "positions") + (phase ? "+phase" : "") +
         (rate ? "+rate" : "") + (style > 0 ? "+" + std::to_string(style) + " style" : "");
}

std::string StateLayout::validate() const {
  if (joints < 1) return "the state needs at least one joint (got " + std::to_string(joints) + ")";
  if (style < 0 || style > kMaxStyle)
    return "the style dimension must be in [0, " + std::to_string(kMaxStyle) + "] (got " + std::to_string(style) + ")";
  if (rate && !phase) return "a phase rate needs the phase in the state";
  if (style > 0 && !rate) return "a style state needs the phase and its rate in the state";
  return "";
}

}  // namespace tandem::model
