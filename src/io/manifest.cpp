#include "tandem/io/manifest.hpp"

#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>

#include "tandem/core/error.hpp"
#include "tandem/core/json_reader.hpp"

namespace tandem::io {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// A non-empty array of non-empty, distinct names.
std::vector<std::string> name_list(const JsonReader& r) {
  std::vector<std::string> n = r.names();
  if (n.empty()) r.fail("must be a non-empty array of names");
  return n;
}

void read_agent(const JsonReader& r, std::vector<std::string>& columns, std::vector<std::string>& nm,
                std::string& unit) {
  r.only({"columns"}, {"names", "unit"});
  columns = name_list(r["columns"]);
  nm = r.has("names") ? r.names("names", static_cast<long long>(columns.size())) : columns;
  if (r.has("unit")) {
    unit = r.string("unit");
    if (unit.empty()) r["unit"].fail("must be a non-empty string");
  }
}

constexpr long long kIntMin = std::numeric_limits<int>::min(), kIntMax = std::numeric_limits<int>::max();

}  // namespace

Manifest load_manifest(const std::string& path) {
  const json j = read_json_file(path, "manifest");
  const JsonReader r(j, "manifest", path);
  r.only({"tandem_manifest", "sampling_period", "human", "robot", "tasks"}, {"time_column", "lcm", "comment"});
  if (r.integer("tandem_manifest", kIntMin, kIntMax) != 1)
    r["tandem_manifest"].fail("must be 1 (the manifest format version)");
  Manifest m;
  m.path = path;
  const fs::path dir = fs::path(path).parent_path();
  read_agent(r["human"], m.human_columns, m.human_names, m.human_unit);
  read_agent(r["robot"], m.robot_columns, m.robot_names, m.robot_unit);
  if (r.has("time_column")) m.time_column = r.string("time_column");
  m.sampling_period = r.number("sampling_period");
  if (!(m.sampling_period > 0.0)) r["sampling_period"].fail("must be a positive number of seconds (the model's step period)");
  const JsonReader tasks = r.array("tasks");
  if (tasks.size() == 0) tasks.fail("must be a non-empty array");
  std::set<std::string> labels;
  for (size_t i = 0; i < tasks.size(); ++i) {
    const JsonReader t = tasks.at(i);
    t.only({"label", "files"});
    ManifestTask mt;
    mt.label = t.string("label");
    if (mt.label.empty()) t["label"].fail("must be a non-empty string");
    if (!labels.insert(mt.label).second) t["label"].fail("task \"" + mt.label + "\" appears twice");
    const JsonReader files = t.array("files");
    if (files.size() < 2) files.fail("task \"" + mt.label + "\" needs at least 2 demonstrations");
    for (size_t k = 0; k < files.size(); ++k) {
      const std::string f = files.at(k).string();
      if (f.empty()) files.at(k).fail("must be a non-empty file name");
      const fs::path p(f);
      mt.files.push_back((p.is_absolute() ? p : dir / p).lexically_normal().string());
    }
    m.tasks.push_back(std::move(mt));
  }
  io::LcmLogSchema& l = m.lcm;
  for (size_t i = 0; i < m.robot_columns.size(); ++i) l.robot_indices.push_back(static_cast<int>(i));
  if (r.has("lcm")) {
    const JsonReader lj = r["lcm"];
    lj.only({}, {"human_channel", "robot_channel", "source_id", "robot_indices"});
    m.lcm_given = true;
    for (const char* k : {"human_channel", "robot_channel"})
      if (lj.has(k) && lj.string(k).empty()) lj[k].fail("must be a non-empty string");
    if (lj.has("human_channel")) l.human_channel = lj.string("human_channel");
    if (lj.has("robot_channel")) l.robot_channel = lj.string("robot_channel");
    if (lj.has("source_id")) l.source_id = static_cast<int>(lj.integer("source_id", kIntMin, kIntMax));
    if (lj.has("robot_indices")) {
      const JsonReader ri = lj.array("robot_indices");
      l.robot_indices.clear();
      for (size_t k = 0; k < ri.size(); ++k) l.robot_indices.push_back(static_cast<int>(ri.at(k).integer(kIntMin, kIntMax)));
    }
  }
  l.human_names = m.human_names;
  l.robot_names = m.robot_names;
  bool any_log = false;
  for (const auto& t : m.tasks)
    for (const auto& f : t.files) any_log = any_log || io::is_lcm_log(f);
  if (any_log) {
    if (m.human_names.size() != 3) r["human"].fail("an LCM log's human is the pose's x, y, z: give 3 human columns");
    if (const std::string e = l.validate(); !e.empty()) (r.has("lcm") ? r["lcm"] : r).fail(e);
  }
  return m;
}

void save_manifest(const Manifest& m, const std::string& path) {
  const fs::path dir = fs::absolute(fs::path(path)).parent_path();
  json j;
  j["tandem_manifest"] = 1;
  if (!m.time_column.empty()) j["time_column"] = m.time_column;
  j["sampling_period"] = m.sampling_period;
  j["human"] = {{"columns", m.human_columns}, {"unit", m.human_unit}};
  if (m.human_names != m.human_columns) j["human"]["names"] = m.human_names;
  j["robot"] = {{"columns", m.robot_columns}, {"unit", m.robot_unit}};
  if (m.robot_names != m.robot_columns) j["robot"]["names"] = m.robot_names;
  if (m.lcm_given)
    j["lcm"] = {{"human_channel", m.lcm.human_channel}, {"robot_channel", m.lcm.robot_channel},
                {"source_id", m.lcm.source_id}, {"robot_indices", m.lcm.robot_indices}};
  j["tasks"] = json::array();
  for (const auto& t : m.tasks) {
    json files = json::array();
    for (const auto& f : t.files) {
      const fs::path rel = fs::absolute(f).lexically_relative(dir);
      files.push_back(!rel.empty() && *rel.begin() != ".." ? rel.string() : f);
    }
    j["tasks"].push_back({{"label", t.label}, {"files", files}});
  }
  std::ofstream out(path);
  require(static_cast<bool>(out), "cannot write '" + path + "'");
  out << j.dump(2) << "\n";
  require(static_cast<bool>(out), "error while writing '" + path + "'");
}

PairedDemonstrations load_task(const Manifest& m, int t) {
  require(t >= 0 && t < static_cast<int>(m.tasks.size()), "manifest: task index out of range");
  io::CsvSchema hs, rs;
  hs.position_columns = m.human_columns;
  rs.position_columns = m.robot_columns;
  hs.time_column = rs.time_column = m.time_column;
  hs.sampling_period = rs.sampling_period = m.sampling_period;
  PairedDemonstrations p;
  for (const auto& f : m.tasks[static_cast<size_t>(t)].files) {
    if (io::is_lcm_log(f)) {
      io::PairedLog l = io::read_paired_log(f, m.lcm);
      p.human.push_back(std::move(l.human));
      p.robot.push_back(std::move(l.robot));
    } else {
      p.human.push_back(io::load_demonstration_csv(f, hs));
      p.robot.push_back(io::load_demonstration_csv(f, rs));
    }
  }
  for (auto& d : p.human) d.dofs = m.human_names;
  for (auto& d : p.robot) d.dofs = m.robot_names;
  return p;
}

}  // namespace tandem::io
