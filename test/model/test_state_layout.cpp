// The state layout [q | q̇ | s | ρ | z] (model::StateLayout): every index and name for every
// combination against an enumeration of the components in order, and validate()'s reasons.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "tandem/core/error.hpp"
#include "tandem/model/state_layout.hpp"

namespace model = tandem::model;
using model::StateLayout;

namespace {

// Every layout of J joints with styles 0 and L (valid or not).
std::vector<StateLayout> all_layouts(int J, int L) {
  std::vector<StateLayout> out;
  for (bool v : {false, true})
    for (bool s : {false, true})
      for (bool r : {false, true})
        for (int z : {0, L}) {
          StateLayout l;
          l.joints = J;
          l.velocities = v;
          l.phase = s;
          l.rate = r;
          l.style = z;
          out.push_back(l);
        }
  return out;
}

// One state component, as the reference enumerates them.
struct Component {
  std::string kind;  // "q", "v", "s", "rho", "z"
  int i = 0;         // joint or style coordinate
};

// The components of a layout in their order, built one by one: the reference for the indices.
std::vector<Component> enumerate(const StateLayout& l) {
  std::vector<Component> c;
  for (int j = 0; j < l.joints; ++j) c.push_back({"q", j});
  if (l.velocities)
    for (int j = 0; j < l.joints; ++j) c.push_back({"v", j});
  if (l.phase) c.push_back({"s", 0});
  if (l.rate) c.push_back({"rho", 0});
  for (int z = 0; z < l.style; ++z) c.push_back({"z", z});
  return c;
}

int position(const std::vector<Component>& c, const std::string& kind, int i) {
  for (size_t k = 0; k < c.size(); ++k)
    if (c[k].kind == kind && c[k].i == i) return static_cast<int>(k);
  return -1;
}

}  // namespace

TEST(StateLayout, IndicesAndNamesOfEveryCombination) {
  int valid = 0;
  for (int J : {1, 3})
    for (const StateLayout& l : all_layouts(J, 2)) {
      const bool ok = !(l.rate && !l.phase) && !(l.style > 0 && !l.rate);
      ASSERT_EQ(l.validate().empty(), ok) << l.describe() << ": " << l.validate();
      if (!ok) continue;
      ++valid;
      const std::vector<Component> c = enumerate(l);
      const std::string what = l.describe() + ", J = " + std::to_string(J);
      EXPECT_EQ(l.dim(), static_cast<int>(c.size())) << what;
      EXPECT_EQ(l.joint_dims(), l.velocities ? 2 * J : J) << what;
      for (int j = 0; j < J; ++j) {
        EXPECT_EQ(l.joint_index(j), position(c, "q", j)) << what;
        EXPECT_EQ(l.velocity_index(j), position(c, "v", j)) << what;  // −1 when absent
      }
      EXPECT_EQ(l.phase_index(), position(c, "s", 0)) << what;
      EXPECT_EQ(l.rate_index(), position(c, "rho", 0)) << what;
      const auto [begin, count] = l.style_range();
      EXPECT_EQ(count, l.style) << what;
      for (int z = 0; z < l.style; ++z) EXPECT_EQ(begin + z, position(c, "z", z)) << what;
      if (l.style == 0) {
        EXPECT_EQ(begin, l.dim()) << what;
      }
      std::vector<std::string> joints;
      for (int j = 0; j < J; ++j) joints.push_back("j" + std::to_string(j));
      const std::vector<std::string> n = l.names(joints);
      ASSERT_EQ(n.size(), c.size()) << what;
      for (size_t k = 0; k < c.size(); ++k) {
        const Component& x = c[k];
        const std::string expect = x.kind == "q"   ? joints[static_cast<size_t>(x.i)]
                                   : x.kind == "v" ? joints[static_cast<size_t>(x.i)] + "/velocity"
                                   : x.kind == "s" ? "phase"
                                   : x.kind == "rho" ? "phase_rate"
                                                     : "style_" + std::to_string(x.i + 1);
        EXPECT_EQ(n[k], expect) << what << ", component " << k;
      }
    }
  EXPECT_EQ(valid, 2 * 8);  // per J: (2 joint kinds) × {none, s, s+ρ, s+ρ+z}
}

TEST(StateLayout, SevenJointExamples) {
  StateLayout l{7, false, true, true, 1};  // the shipped YuMi model: [q | s | ρ | z]
  EXPECT_EQ(l.dim(), 10);
  EXPECT_EQ(l.phase_index(), 7);
  EXPECT_EQ(l.rate_index(), 8);
  EXPECT_EQ(l.style_range(), std::make_pair(9, 1));
  EXPECT_EQ(l.describe(), "positions+phase+rate+1 style");
  l.velocities = true;  // [q | q̇ | s | ρ | z]: ρ after the 14 joint components, not at J + 1
  EXPECT_EQ(l.dim(), 17);
  EXPECT_EQ(l.velocity_index(0), 7);
  EXPECT_EQ(l.velocity_index(6), 13);
  EXPECT_EQ(l.phase_index(), 14);
  EXPECT_EQ(l.rate_index(), 15);
  EXPECT_NE(l.rate_index(), l.joints + 1);  // the former evaluation rule (i_rate = Q + 1)
  EXPECT_EQ(l.style_range(), std::make_pair(16, 1));
  EXPECT_EQ(l.describe(), "positions+velocities+phase+rate+1 style");
  const StateLayout p{7};
  EXPECT_EQ(p.dim(), 7);
  EXPECT_EQ(p.phase_index(), -1);
  EXPECT_EQ(p.rate_index(), -1);
  EXPECT_EQ(p.velocity_index(2), -1);
  EXPECT_EQ(p.style_range(), std::make_pair(7, 0));
  EXPECT_EQ(p.describe(), "positions");
}

TEST(StateLayout, ValidateNamesTheFirstProblem) {
  const auto why = [](StateLayout l) { return l.validate(); };
  EXPECT_EQ(why({7, false, true, true, 1}), "");
  EXPECT_EQ(why({1}), "");
  EXPECT_NE(why({0}).find("at least one joint"), std::string::npos);
  EXPECT_NE(why({-3, false, true, true, 1}).find("at least one joint"), std::string::npos);
  EXPECT_NE(why({7, false, true, true, 17}).find("style dimension must be in [0, 16]"), std::string::npos);
  EXPECT_NE(why({7, false, true, true, -1}).find("style dimension"), std::string::npos);
  EXPECT_EQ(why({7, false, false, true, 0}), "a phase rate needs the phase in the state");
  EXPECT_EQ(why({7, true, true, false, 2}), "a style state needs the phase and its rate in the state");
  EXPECT_EQ(why({7, false, false, false, 1}), "a style state needs the phase and its rate in the state");
  EXPECT_EQ(why({7, false, true, true, 16}), "");
}

TEST(StateLayout, OutOfRangeJointsAndNameCountsThrow) {
  const StateLayout l{3, true, true, true, 0};
  EXPECT_THROW(l.joint_index(3), tandem::Error);
  EXPECT_THROW(l.joint_index(-1), tandem::Error);
  EXPECT_THROW(l.velocity_index(3), tandem::Error);
  EXPECT_THROW(l.names({"a", "b"}), tandem::Error);
  EXPECT_NO_THROW(l.names({"a", "b", "c"}));
}
