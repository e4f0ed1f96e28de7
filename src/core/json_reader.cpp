#include "tandem/core/json_reader.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <set>

#include "tandem/core/error.hpp"

namespace tandem {

namespace {

bool listed(const std::string& key, std::initializer_list<const char*> list) {
  for (const char* k : list)
    if (key == k) return true;
  return false;
}

// "a", "\"a\" or \"b\"", "\"a\", \"b\" or \"c\"".
std::string alternatives(const std::vector<const char*>& names) {
  std::string s;
  std::size_t i = 0;
  for (const char* n : names) {
    if (i > 0) s += i + 1 == names.size() ? " or " : ", ";
    s += std::string("\"") + n + "\"";
    ++i;
  }
  return s;
}

}  // namespace

JsonReader::JsonReader(const nlohmann::json& document, std::string what, std::string file)
    : node_(&document), what_(std::move(what)), file_(std::move(file)) {}

JsonReader::JsonReader(const JsonReader& parent, const nlohmann::json& node, std::string path)
    : node_(&node), what_(parent.what_), file_(parent.file_), path_(std::move(path)) {}

std::string JsonReader::message(const std::string& reason) const {
  return (file_.empty() ? "" : file_ + ": ") + what_ + ": " + (path_.empty() ? "(top level)" : path_) + ": " +
         reason;
}

void JsonReader::fail(const std::string& reason) const { throw Error(message(reason)); }

void JsonReader::fail_field(const std::string& key, const std::string& reason) const {
  JsonReader(*this, *node_, path_.empty() ? key : path_ + "." + key).fail(reason);
}

void JsonReader::wrong_type(const std::string& expected) const {
  fail("expected " + expected + ", got " + node_->type_name());
}

// ---- objects ------------------------------------------------------------------------------------

void JsonReader::only(std::initializer_list<const char*> required, std::initializer_list<const char*> optional) const {
  if (!node_->is_object()) wrong_type("an object");
  for (auto it = node_->begin(); it != node_->end(); ++it)
    if (!listed(it.key(), required) && !listed(it.key(), optional))
      fail_field(it.key(), "unknown field");
  for (const char* k : required)
    if (!node_->contains(k)) fail_field(k, "required field missing");
}

bool JsonReader::has(const char* key) const { return node_->is_object() && node_->contains(key); }

JsonReader JsonReader::operator[](const char* key) const {
  if (!node_->is_object()) wrong_type("an object");
  const auto it = node_->find(key);
  if (it == node_->end()) fail_field(key, "required field missing");
  return JsonReader(*this, *it, path_.empty() ? std::string(key) : path_ + "." + key);
}

JsonReader JsonReader::object(const char* key) const {
  JsonReader r = (*this)[key];
  if (!r.node_->is_object()) r.wrong_type("an object");
  return r;
}

JsonReader JsonReader::array(const char* key, long long n) const {
  JsonReader r = (*this)[key];
  r.expect_array(n);
  return r;
}

// ---- arrays -------------------------------------------------------------------------------------

const JsonReader& JsonReader::expect_array(long long n) const {
  if (!node_->is_array()) wrong_type(n >= 0 ? "an array of " + std::to_string(n) + " entries" : "an array");
  if (n >= 0 && node_->size() != static_cast<std::size_t>(n))
    fail("has " + std::to_string(node_->size()) + " entries, expected " + std::to_string(n));
  return *this;
}

std::size_t JsonReader::size() const { return node_->is_array() || node_->is_object() ? node_->size() : 0; }

JsonReader JsonReader::at(std::size_t i) const {
  expect_array();
  if (i >= node_->size()) fail("has " + std::to_string(node_->size()) + " entries, entry " + std::to_string(i) + " is missing");
  return JsonReader(*this, (*node_)[i], path_ + "[" + std::to_string(i) + "]");
}

// ---- values -------------------------------------------------------------------------------------

bool JsonReader::is_null() const { return node_->is_null(); }

double JsonReader::number() const {
  if (!node_->is_number()) wrong_type("a number");
  const double v = node_->get<double>();
  if (!std::isfinite(v)) fail("must be finite");
  return v;
}

long long JsonReader::integer(long long lo, long long hi) const {
  if (!node_->is_number_integer()) wrong_type("an integer");
  const auto range = [&] { return "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got "; };
  if (node_->is_number_unsigned()) {  // may exceed long long: compare unsigned
    const auto u = node_->get<std::uint64_t>();
    if (hi < 0 || u > static_cast<std::uint64_t>(hi) || (lo > 0 && u < static_cast<std::uint64_t>(lo)))
      fail(range() + std::to_string(u));
    return static_cast<long long>(u);
  }
  const auto v = node_->get<std::int64_t>();
  if (v < lo || v > hi) fail(range() + std::to_string(v));
  return v;
}

std::uint64_t JsonReader::count() const {
  if (!node_->is_number_integer()) wrong_type("a non-negative integer");
  if (node_->is_number_unsigned()) return node_->get<std::uint64_t>();
  const auto v = node_->get<std::int64_t>();
  if (v < 0) fail("must be >= 0, got " + std::to_string(v));
  return static_cast<std::uint64_t>(v);
}

std::string JsonReader::string() const {
  if (!node_->is_string()) wrong_type("a string");
  return node_->get<std::string>();
}

bool JsonReader::boolean() const {
  if (!node_->is_boolean()) wrong_type("true or false");
  return node_->get<bool>();
}

std::size_t JsonReader::choice(const std::vector<const char*>& names) const {
  const std::string s = string();
  std::size_t i = 0;
  for (const char* n : names) {
    if (s == n) return i;
    ++i;
  }
  fail("must be " + alternatives(names) + ", got \"" + s + "\"");
}

std::vector<std::string> JsonReader::names(long long n) const {
  expect_array(n);
  std::vector<std::string> out;
  out.reserve(node_->size());
  std::set<std::string> seen;
  for (std::size_t i = 0; i < node_->size(); ++i) {
    const JsonReader e = at(i);
    out.push_back(e.string());
    if (out.back().empty()) e.fail("must be a non-empty name");
    if (!seen.insert(out.back()).second) e.fail("\"" + out.back() + "\" appears twice");
  }
  return out;
}

Eigen::VectorXd JsonReader::numbers(Eigen::Index n) const {
  expect_array(n);
  Eigen::VectorXd v(static_cast<Eigen::Index>(node_->size()));
  for (std::size_t i = 0; i < node_->size(); ++i) {
    const nlohmann::json& e = (*node_)[i];
    // The path of an entry is made only for a bad one (a model file has long arrays).
    if (e.is_number() && std::isfinite(e.get<double>()))
      v(static_cast<Eigen::Index>(i)) = e.get<double>();
    else
      at(i).number();  // throws with the entry's path
  }
  return v;
}

// ---- files --------------------------------------------------------------------------------------

nlohmann::json read_json_file(const std::string& path, const std::string& what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": " + what + ": cannot open the file");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // parse_error, and out_of_range for a number that overflows (1E999)
    throw Error(path + ": " + what + ": not valid JSON (truncated or damaged?): " + e.what());
  }
}

}  // namespace tandem
