#include "tandem/io/manifest.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "tandem/core/error.hpp"

namespace tandem::io {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

[[noreturn]] void bad(const std::string& file, const std::string& what) {
  throw Error(file + ": " + what);
}

std::vector<std::string> names(const json& j, const std::string& file, const std::string& key) {
  if (!j.is_array() || j.empty()) bad(file, "'" + key + "' must be a non-empty array of strings");
  std::vector<std::string> out;
  std::set<std::string> seen;
  for (const auto& s : j) {
    if (!s.is_string() || s.get<std::string>().empty())
      bad(file, "'" + key + "' must contain non-empty strings");
    if (!seen.insert(s.get<std::string>()).second)
      bad(file, "'" + key + "' names '" + s.get<std::string>() + "' twice");
    out.push_back(s.get<std::string>());
  }
  return out;
}

void only_keys(const json& j, const std::set<std::string>& allowed, const std::string& file,
               const std::string& where) {
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!allowed.count(it.key())) bad(file, "unknown field '" + it.key() + "' in " + where);
}

void read_agent(const json& j, const std::string& file, const std::string& who,
                std::vector<std::string>& columns, std::vector<std::string>& nm, std::string& unit) {
  if (!j.is_object()) bad(file, "'" + who + "' must be an object");
  only_keys(j, {"columns", "names", "unit"}, file, "'" + who + "'");
  if (!j.contains("columns")) bad(file, "'" + who + "' has no 'columns'");
  columns = names(j["columns"], file, who + ".columns");
  nm = columns;
  if (j.contains("names")) {
    nm = names(j["names"], file, who + ".names");
    if (nm.size() != columns.size())
      bad(file, who + ".names has " + std::to_string(nm.size()) + " entries but " + who +
                    ".columns has " + std::to_string(columns.size()));
  }
  if (j.contains("unit")) {
    if (!j["unit"].is_string() || j["unit"].get<std::string>().empty())
      bad(file, who + ".unit must be a non-empty string");
    unit = j["unit"].get<std::string>();
  }
}

}  // namespace

Manifest load_manifest(const std::string& path) {
  std::ifstream in(path);
  require(static_cast<bool>(in), path + ": cannot open the manifest");
  json j;
  try {
    j = json::parse(in);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number that overflows
    bad(path, std::string("not valid JSON (") + e.what() + ")");
  }
  if (!j.is_object()) bad(path, "a manifest must be a JSON object");
  only_keys(j, {"tandem_manifest", "sampling_period", "time_column", "human", "robot", "tasks",
                "lcm", "comment"},
            path, "the manifest");
  if (!j.contains("tandem_manifest") || !j["tandem_manifest"].is_number_integer() ||
      j["tandem_manifest"].get<int>() != 1)
    bad(path, "'tandem_manifest' must be 1 (the manifest format version)");
  Manifest m;
  m.path = path;
  const fs::path dir = fs::path(path).parent_path();
  if (!j.contains("human") || !j.contains("robot")) bad(path, "'human' and 'robot' are required");
  read_agent(j["human"], path, "human", m.human_columns, m.human_names, m.human_unit);
  read_agent(j["robot"], path, "robot", m.robot_columns, m.robot_names, m.robot_unit);
  if (j.contains("time_column")) {
    if (!j["time_column"].is_string()) bad(path, "'time_column' must be a string");
    m.time_column = j["time_column"].get<std::string>();
  }
  if (j.contains("sampling_period")) {
    if (!j["sampling_period"].is_number() || !(j["sampling_period"].get<double>() > 0) ||
        !std::isfinite(j["sampling_period"].get<double>()))
      bad(path, "'sampling_period' must be a positive number of seconds");
    m.sampling_period = j["sampling_period"].get<double>();
  }
  if (m.sampling_period <= 0.0)
    bad(path, "'sampling_period' is required (the model's step period, seconds)");
  if (!j.contains("tasks") || !j["tasks"].is_array() || j["tasks"].empty())
    bad(path, "'tasks' must be a non-empty array");
  std::set<std::string> labels;
  for (const auto& t : j["tasks"]) {
    if (!t.is_object()) bad(path, "each task must be an object");
    only_keys(t, {"label", "files"}, path, "a task");
    if (!t.contains("label") || !t["label"].is_string() || t["label"].get<std::string>().empty())
      bad(path, "each task needs a non-empty 'label'");
    ManifestTask mt;
    mt.label = t["label"].get<std::string>();
    if (!labels.insert(mt.label).second) bad(path, "task '" + mt.label + "' appears twice");
    if (!t.contains("files") || !t["files"].is_array() || t["files"].size() < 2)
      bad(path, "task '" + mt.label + "' needs 'files' with at least 2 demonstrations");
    for (const auto& f : t["files"]) {
      if (!f.is_string() || f.get<std::string>().empty())
        bad(path, "task '" + mt.label + "': file names must be non-empty strings");
      const fs::path p(f.get<std::string>());
      mt.files.push_back((p.is_absolute() ? p : dir / p).lexically_normal().string());
    }
    m.tasks.push_back(std::move(mt));
  }
  io::LcmLogSchema& l = m.lcm;
  for (size_t i = 0; i < m.robot_columns.size(); ++i) l.robot_indices.push_back(static_cast<int>(i));
  if (j.contains("lcm")) {
    const json& lj = j["lcm"];
    if (!lj.is_object()) bad(path, "'lcm' must be an object");
    only_keys(lj, {"human_channel", "robot_channel", "source_id", "robot_indices"}, path, "'lcm'");
    m.lcm_given = true;
    for (const char* k : {"human_channel", "robot_channel"})
      if (lj.contains(k) && (!lj[k].is_string() || lj[k].get<std::string>().empty()))
        bad(path, std::string("'lcm.") + k + "' must be a non-empty string");
    if (lj.contains("human_channel")) l.human_channel = lj["human_channel"].get<std::string>();
    if (lj.contains("robot_channel")) l.robot_channel = lj["robot_channel"].get<std::string>();
    if (lj.contains("source_id")) {
      if (!lj["source_id"].is_number_integer()) bad(path, "'lcm.source_id' must be an integer (-1: any)");
      l.source_id = lj["source_id"].get<int>();
    }
    if (lj.contains("robot_indices")) {
      if (!lj["robot_indices"].is_array()) bad(path, "'lcm.robot_indices' must be an array of integers");
      l.robot_indices.clear();
      for (const auto& v : lj["robot_indices"]) {
        if (!v.is_number_integer()) bad(path, "'lcm.robot_indices' must be an array of integers");
        l.robot_indices.push_back(v.get<int>());
      }
    }
  }
  l.human_names = m.human_names;
  l.robot_names = m.robot_names;
  bool any_log = false;
  for (const auto& t : m.tasks)
    for (const auto& f : t.files) any_log = any_log || io::is_lcm_log(f);
  if (any_log) {
    if (m.human_names.size() != 3) bad(path, "an LCM log's human is the pose's x, y, z: give 3 human columns");
    if (const std::string e = l.validate(); !e.empty()) bad(path, e);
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
