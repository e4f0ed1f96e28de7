// The training manifest's reader (core/json_reader.hpp): the shipped manifest loads, and every
// damaged one is refused in the one format "<file>: manifest: <field>: <reason>".
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "tandem/core/error.hpp"
#include "tandem/io/manifest.hpp"
#include "test_util.hpp"

using nlohmann::json;

namespace {

// The shipped manifest with absolute file paths (so that a copy elsewhere finds the files).
json shipped() {
  const std::string dir = tandem::test::data_dir() + "/synthetic_handover";
  json j = json::parse(tandem::test::read_file(dir + "/manifest.json"));
  for (auto& t : j["tasks"])
    for (auto& f : t["files"]) f = dir + "/" + f.get<std::string>();
  return j;
}

// The loader's message after "<file>: manifest: ", or what went wrong.
std::string load_error(const json& j) {
  tandem::test::TempFile f("manifest.json", j.dump());
  try {
    tandem::io::load_manifest(f.path());
  } catch (const tandem::Error& e) {
    const std::string m = e.what(), head = f.path() + ": manifest: ";
    return m.rfind(head, 0) == 0 ? m.substr(head.size()) : "(not in the one format) " + m;
  }
  return "(loaded without error)";
}

}  // namespace

TEST(Manifest, TheShippedManifestLoads) {
  const tandem::io::Manifest m = tandem::io::load_manifest(tandem::test::data_dir() + "/synthetic_handover/manifest.json");
  ASSERT_EQ(m.tasks.size(), 2u);
  EXPECT_EQ(m.tasks[0].label, "handover_mid");
  EXPECT_EQ(m.tasks[0].files.size(), 8u);
  EXPECT_EQ(m.human_columns, (std::vector<std::string>{"hand_x", "hand_y", "hand_z"}));
  EXPECT_EQ(m.robot_names.size(), 7u);
  EXPECT_EQ(m.sampling_period, 0.05);
  EXPECT_FALSE(m.lcm_given);
  json j = shipped();
  j["comment"] = {{"any", "thing"}};
  j["lcm"] = {{"source_id", -1}, {"robot_indices", {0, 1, 2, 3, 4, 5, 6}}};
  EXPECT_EQ(load_error(j), "(loaded without error)");
}

TEST(Manifest, DamagedManifestsAreRefusedWithTheirField) {
  struct Case {
    const char* name;
    std::function<void(json&)> damage;
    const char* message;
  };
  const std::vector<Case> cases = {
      {"unknown field", [](json& j) { j["colour"] = 1; }, "colour: unknown field"},
      {"missing human", [](json& j) { j.erase("human"); }, "human: required field missing"},
      {"missing period", [](json& j) { j.erase("sampling_period"); }, "sampling_period: required field missing"},
      {"version", [](json& j) { j["tandem_manifest"] = 2; }, "tandem_manifest: must be 1 (the manifest format version)"},
      {"version wraps", [](json& j) { j["tandem_manifest"] = 4294967297ULL; },  // get<int> would read 1
       "tandem_manifest: must be in [-2147483648, 2147483647], got 4294967297"},
      {"negative period", [](json& j) { j["sampling_period"] = -0.05; },
       "sampling_period: must be a positive number of seconds (the model's step period)"},
      {"period as text", [](json& j) { j["sampling_period"] = "0.05"; }, "sampling_period: expected a number, got string"},
      {"agent field", [](json& j) { j["robot"]["colour"] = 1; }, "robot.colour: unknown field"},
      {"no columns", [](json& j) { j["human"].erase("columns"); }, "human.columns: required field missing"},
      {"empty columns", [](json& j) { j["human"]["columns"] = json::array(); }, "human.columns: must be a non-empty array of names"},
      {"duplicate column", [](json& j) { j["human"]["columns"][2] = "hand_x"; }, "human.columns[2]: \"hand_x\" appears twice"},
      {"names count", [](json& j) { j["robot"]["names"] = {"a", "b"}; }, "robot.names: has 2 entries, expected 7"},
      {"empty unit", [](json& j) { j["robot"]["unit"] = ""; }, "robot.unit: must be a non-empty string"},
      {"no tasks", [](json& j) { j["tasks"] = json::array(); }, "tasks: must be a non-empty array"},
      {"task field", [](json& j) { j["tasks"][1]["weight"] = 2; }, "tasks[1].weight: unknown field"},
      {"duplicate label", [](json& j) { j["tasks"][1]["label"] = "handover_mid"; },
       "tasks[1].label: task \"handover_mid\" appears twice"},
      {"one file", [](json& j) { j["tasks"][0]["files"] = json::array({j["tasks"][0]["files"][0]}); },
       "tasks[0].files: task \"handover_mid\" needs at least 2 demonstrations"},
      {"file name", [](json& j) { j["tasks"][0]["files"][3] = 3; }, "tasks[0].files[3]: expected a string, got number"},
      {"lcm field", [](json& j) { j["lcm"] = {{"channel", "X"}}; }, "lcm.channel: unknown field"},
      {"lcm source", [](json& j) { j["lcm"] = {{"source_id", 1.5}}; }, "lcm.source_id: expected an integer, got number"},
      {"lcm index", [](json& j) { j["lcm"] = {{"robot_indices", {0, "1"}}}; }, "lcm.robot_indices[1]: expected an integer, got string"},
      {"lcm channel", [](json& j) { j["lcm"] = {{"human_channel", ""}}; }, "lcm.human_channel: must be a non-empty string"},
  };
  for (const Case& c : cases) {
    json j = shipped();
    c.damage(j);
    EXPECT_EQ(load_error(j), c.message) << c.name;
  }
}
