// The state layout [q | q̇ | s | ρ | z] (model::StateLayout): every index and name for every
// combination against an enumeration of the components in order, validate()'s reasons, the
// rate index of a positions+velocities state on a trained model, and the model file's
// "state_layout" object: saved and loaded for every layout, and files with the former separate
// keys loading to the same layout and the same filter, bit for bit.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "model_fixture.hpp"
#include "tandem/core/error.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/model/bundle_json.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "tandem/model/state_layout.hpp"
#include "tandem/model/training.hpp"

using nlohmann::json;
using tandem::test::TempFile;
namespace io = tandem::io;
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

// A GP of D inputs and E outputs on 4 fixed points (not trained: fixed hyper-parameters).
std::shared_ptr<const tandem::gp::GpModel> tiny_gp(int D, int E, double slope) {
  Eigen::MatrixXd X(4, D);
  for (int i = 0; i < 4; ++i)
    for (int d = 0; d < D; ++d) X(i, d) = std::sin(1.0 + 3.0 * i + 0.7 * d);
  const Eigen::MatrixXd Y = slope * X.leftCols(1).replicate(1, E);
  tandem::gp::GpHyper h{Eigen::MatrixXd::Constant(E, D, 0.0), Eigen::VectorXd::Constant(E, -1.0),
                        Eigen::VectorXd::Constant(E, -3.0)};
  return std::make_shared<const tandem::gp::GpModel>(X, Y, h, Eigen::VectorXd::Zero(E));
}

// A one-task bundle with this layout: two joints, one human coordinate.
model::Bundle tiny_bundle(const StateLayout& l) {
  model::Bundle b;
  b.human_dofs = {"hand_x"};
  b.robot_dofs.clear();
  for (int j = 0; j < l.joints; ++j) b.robot_dofs.push_back("joint_" + std::to_string(j + 1));
  b.layout = l;
  b.period = 0.01;
  const int D = l.dim();
  model::TaskModel t;
  t.label = "reach";
  t.filter = std::make_shared<const tandem::filter::GpAdfModel>(tiny_gp(D, D, 0.01), tiny_gp(D, 1, 0.5));
  t.initial_mean = Eigen::VectorXd::LinSpaced(D, 0.0, 0.5);
  t.initial_cov = 0.01 * Eigen::MatrixXd::Identity(D, D);
  t.demonstrations = 2;
  t.mean_duration = 1.0;
  t.human_gpmp.resize(1);
  t.robot_gpmp.resize(static_cast<size_t>(l.joints));
  t.f_record.pool = t.h_record.pool = 4;
  t.f_record.selection = t.h_record.selection = "all";
  t.f_record.nlml.assign(static_cast<size_t>(D), 0.0);
  t.h_record.nlml = {0.0};
  b.tasks.push_back(t);
  b.provenance.tool = "tandem test";
  return b;
}

// The file as tandem wrote it before the "state_layout" object: the four separate keys.
void to_old_keys(json& j) {
  const json o = j.at("state_layout");
  j.erase("state_layout");
  j["state"] = o.at("velocities").get<bool>() ? "positions+velocities" : "positions";
  j["phase_in_state"] = o.at("phase");
  j["phase_rate_in_state"] = o.at("rate");
  j["style_dims"] = o.at("style");
}

model::Bundle load_json(const json& j) {
  TempFile f("m.json", j.dump());
  return model::load_bundle(f.path());
}

template <typename F>
std::string load_error(const model::Bundle& b, F&& damage) {
  json j = model::bundle_to_json(b);
  damage(j);
  try {
    load_json(j);
  } catch (const tandem::Error& e) {
    return e.what();
  }
  return "(loaded without error)";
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

// What the evaluation relies on (eval/evaluation.cpp, the step limiter and the speed bank):
// TrainOptions::layout gives the state train_task builds, so its rate index holds ρ = 1/(K − 1)
// also in a positions+velocities state, where the former rule J + 1 points at another component
// (here the phase; with 7 joints the second joint's velocity).
TEST(StateLayout, TrainedVelocityStateHasTheRateAtItsLayoutIndex) {
  const int R = 6;
  const double period = 0.05;
  std::vector<tandem::io::Demonstration> H, Q;
  double mean_rate = 0.0;
  for (int r = 0; r < R; ++r) {
    const double a = 0.2 + 0.1 * r;
    const int n = 31 + 4 * r;  // durations 1.5 … 2.5 s: K = n steps, ρ = 1/(n − 1)
    mean_rate += 1.0 / double(n - 1) / R;
    for (bool human : {true, false}) (human ? H : Q).push_back(tandem::test::analytic_demo(a, n, period, human));
  }
  model::TrainOptions o = tandem::test::small_train_options();
  o.velocities = true;
  o.style = 1;
  const StateLayout l = o.layout(1, R);
  EXPECT_EQ(l, (StateLayout{1, true, true, true, 1}));
  const model::TaskModel tm = model::train_task("amp", H, Q, period, o);
  ASSERT_EQ(tm.filter->state_dim(), l.dim());
  EXPECT_EQ(tm.filter->target(l.phase_index()), tandem::filter::Targets::advance);  // s advances by ρ
  EXPECT_NEAR(tm.initial_mean(l.rate_index()), mean_rate, 1e-14);
  EXPECT_EQ(tm.filter->target(l.rate_index()), tandem::filter::Targets::delta);  // Δρ = 0
  EXPECT_EQ(tm.filter->target(l.velocity_index(0)), tandem::filter::Targets::absolute);  // a joint output
  // [q | q̇ | s | ρ | z] = indices 0 | 1 | 2 | 3 | 4: the former rule J + 1 = 2 is the phase, 0 at the start.
  EXPECT_EQ(l.rate_index(), 3);
  EXPECT_EQ(l.joints + 1, l.phase_index());
  EXPECT_EQ(tm.initial_mean(l.joints + 1), 0.0);
}

TEST(StateLayout, FileObjectRoundTripsForEveryLayout) {
  for (const StateLayout& l : all_layouts(2, 3)) {
    if (!l.validate().empty()) continue;
    const model::Bundle b = tiny_bundle(l);
    const json j = model::bundle_to_json(b);
    const std::string what = l.describe();
    EXPECT_EQ(j.at("state_layout"), (json{{"joints", 2}, {"velocities", l.velocities}, {"phase", l.phase},
                                           {"rate", l.rate}, {"style", l.style}}))
        << what;
    for (const char* old : {"state", "phase_in_state", "phase_rate_in_state", "style_dims"})
      EXPECT_FALSE(j.contains(old)) << what << ": " << old;
    EXPECT_EQ(j.at("dims").at("state"), l.dim()) << what;
    EXPECT_EQ(j.at("state_names").get<std::vector<std::string>>(), l.names(b.robot_dofs)) << what;
    const model::Bundle back = load_json(j);
    EXPECT_EQ(back.layout, l) << what;
    EXPECT_EQ(model::bundle_to_json(back), j) << what;
    // The same file with the former keys: the same layout, and saved again in the new form.
    json old = j;
    to_old_keys(old);
    const model::Bundle from_old = load_json(old);
    EXPECT_EQ(from_old.layout, l) << what;
    EXPECT_EQ(model::bundle_to_json(from_old), j) << what;
  }
}

TEST(StateLayout, FormerKeysLoadToTheSameFilterBitForBit) {
  const model::Bundle& b = tandem::test::small_bundle();  // [q | s | ρ | z], two tasks
  TempFile f("new.json", "");
  model::save_bundle(b, f.path());
  json j = json::parse(tandem::test::read_file(f.path()));
  to_old_keys(j);
  EXPECT_EQ(j["state"], "positions");
  EXPECT_EQ(j["phase_in_state"], true);
  EXPECT_EQ(j["phase_rate_in_state"], true);
  EXPECT_EQ(j["style_dims"], 1);
  TempFile g("old.json", j.dump(1));
  const model::Bundle old = model::load_bundle(g.path());
  EXPECT_EQ(old.layout, b.layout);
  const io::Manifest m = io::load_manifest(tandem::test::synthetic_manifest());
  const Eigen::MatrixXd obs = model::resample(io::load_task(m, 0).human[0], b.period);
  const Eigen::MatrixXd Sp = 1e-6 * Eigen::MatrixXd::Identity(3, 3);
  ASSERT_EQ(old.tasks.size(), b.tasks.size());
  for (size_t t = 0; t < b.tasks.size(); ++t) {
    const model::FilteredSequence r1 = model::filter_sequence(b.tasks[t], obs, Sp);
    const model::FilteredSequence r2 = model::filter_sequence(old.tasks[t], obs, Sp);
    EXPECT_TRUE(tandem::test::same_bits(r1.mean, r2.mean)) << "task " << t;
    EXPECT_TRUE(tandem::test::same_bits(r1.sd, r2.sd)) << "task " << t;
    EXPECT_TRUE(tandem::test::same_bits(r1.log_lik, r2.log_lik)) << "task " << t;
    EXPECT_EQ(r1.status, r2.status);
  }
  // Saved again, an old file becomes the new file, byte for byte.
  TempFile h("again.json", "");
  model::save_bundle(old, h.path());
  EXPECT_EQ(tandem::test::read_file(h.path()), tandem::test::read_file(f.path()));
}

TEST(StateLayout, BadLayoutsInTheFileAreRejectedWithTheirField) {
  const model::Bundle b = tiny_bundle(StateLayout{2, true, true, true, 1});
  struct Case {
    const char* name;
    std::function<void(json&)> damage;
    const char* reason;
  };
  const std::vector<Case> cases = {
      {"both forms", [](json& j) { j["style_dims"] = 1; }, "style_dims: not with \"state_layout\""},
      {"neither form", [](json& j) { j.erase("state_layout"); }, "state_layout: missing"},
      {"part of the old form", [](json& j) { to_old_keys(j); j.erase("style_dims"); }, "style_dims: missing"},
      {"not an object", [](json& j) { j["state_layout"] = 3; }, "state_layout: expected an object, got number"},
      {"unknown field", [](json& j) { j["state_layout"]["torques"] = true; }, "state_layout.torques: unknown field"},
      {"missing field", [](json& j) { j["state_layout"].erase("rate"); }, "state_layout.rate: required field missing"},
      {"joints differ", [](json& j) { j["state_layout"]["joints"] = 3; }, "state_layout.joints: 3, but dims.joints is 2"},
      {"flag type", [](json& j) { j["state_layout"]["phase"] = 1; }, "state_layout.phase: expected true or false, got number"},
      {"style range", [](json& j) { j["state_layout"]["style"] = 17; }, "state_layout.style: must be in [0, 16], got 17"},
      {"rate without phase", [](json& j) { j["state_layout"]["phase"] = false; }, "state_layout: a phase rate needs the phase"},
      {"style without rate", [](json& j) { j["state_layout"]["rate"] = false; }, "state_layout: a style state needs the phase and its rate"},
      {"dimension", [](json& j) { j["state_layout"]["velocities"] = false; }, "dims.state: 7 does not fit 2 joints with a positions+phase+rate+1 style state"},
      {"old kind", [](json& j) { to_old_keys(j); j["state"] = "torques"; }, "state: must be \"positions\" or \"positions+velocities\", got \"torques\""},
      {"old flag type", [](json& j) { to_old_keys(j); j["phase_in_state"] = 1; }, "phase_in_state: expected true or false, got number"},
      {"old rate without phase", [](json& j) { to_old_keys(j); j["phase_in_state"] = false; }, "phase_rate_in_state: a phase rate needs the phase"},
      {"old style range", [](json& j) { to_old_keys(j); j["style_dims"] = 17; }, "style_dims: must be in [0, 16], got 17"},
  };
  for (const Case& c : cases) {
    const std::string msg = load_error(b, c.damage);
    EXPECT_NE(msg.find(c.reason), std::string::npos) << c.name << ": " << msg;
    EXPECT_NE(msg.find("model file"), std::string::npos) << c.name << ": " << msg;
  }
  EXPECT_NO_THROW(load_json(model::bundle_to_json(b)));
}

TEST(StateLayout, BundleCheckRefusesALayoutThatDoesNotFitTheRobot) {
  model::Bundle b = tiny_bundle(StateLayout{2, false, true, true, 0});
  EXPECT_NO_THROW(b.check());
  b.layout.joints = 3;
  EXPECT_THROW(b.check(), tandem::Error);
  b.layout = StateLayout{2, false, false, true, 0};
  EXPECT_THROW(b.check(), tandem::Error);
}
