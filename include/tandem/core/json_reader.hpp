#pragma once
/// @file
/// The strict reader of tandem's JSON files: the model file, the task recognizer inside it (or
/// on its own), the training manifest and the tandemd config all read through it, with one
/// set of rules and one error format.
///
/// Rules. An object's fields are declared (`only`): an unknown field is an error (a misspelt
/// field would otherwise be silently ignored), and so is a missing required one. Every value
/// is read as one type and a value of another type is an error (no conversion: 2.5 is not an
/// integer, "1" is not a number, 1 is not true). Numbers must be finite. Integers are range
/// checked against the full JSON value, so 2⁶⁴ − 1 is out of range, never wrapped to −1.
///
/// Errors. One tandem::Error with the message
///     <file>: <what>: <field>: <reason>
/// `file` is the path of the file (left out, with its ": ", when the JSON came from memory),
/// `what` the kind of document ("model file", "recognizer", "manifest", "tandemd config"),
/// `field` the JSON path of the offending value (`tasks[0].f.log_sf[1]`; "(top level)" for
/// the document itself) and `reason` what is wrong with it:
///     /tmp/m.json: model file: tasks[0].f.n: expected an integer, got number
///     manifest.json: manifest: human.columns[2]: "hand_x" appears twice
/// A reader is a cursor: (document kind, file, path, the value there). Children are made with
/// `operator[]` (an object's field) and `at` (an array's entry), and a whole sub-document can be
/// read by a function that takes a reader: the recognizer inside a model file then reports
/// `model file: recognizer.features.points: …`, and on its own `recognizer: features.points: …`.
///
/// Usage:
///     JsonReader r(j, "model file");
///     r.only({"format", "period_s", "tasks"}, {"comment"});
///     const double period = r.number("period_s");
///     const JsonReader tasks = r.array("tasks");
///     for (std::size_t i = 0; i < tasks.size(); ++i) read_task(tasks.at(i));

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

namespace tandem {

class JsonReader {
 public:
  /// A reader of the whole document `document` (kept by reference: it must outlive the
  /// reader and its children). `what` names the kind of document; `file`, when not empty,
  /// starts every message.
  JsonReader(const nlohmann::json& document, std::string what, std::string file = {});

  const nlohmann::json& json() const { return *node_; }
  /// The JSON path of this value: "" for the document, else "tasks[0].f", "tasks[0].targets[3]".
  const std::string& path() const { return path_; }
  /// "<file>: <what>: <field>: <reason>" for this value.
  std::string message(const std::string& reason) const;
  /// Throws tandem::Error(message(reason)).
  [[noreturn]] void fail(const std::string& reason) const;
  /// Throws as fail() on field `key` of this object would, whether the field is there or not
  /// (for a rule that ties fields together, broken by a default value).
  [[noreturn]] void fail_field(const std::string& key, const std::string& reason) const;

  // ---- objects ------------------------------------------------------------------------------
  /// This value must be an object holding every field of `required`, and no field outside
  /// `required` and `optional`. Fields are checked in the order given, so the first missing
  /// one is named.
  void only(std::initializer_list<const char*> required, std::initializer_list<const char*> optional = {}) const;
  /// This value is an object that has field `key`.
  bool has(const char* key) const;
  /// Field `key` of this object (which must be an object and have it).
  JsonReader operator[](const char* key) const;
  /// Field `key`, which must be an object.
  JsonReader object(const char* key) const;
  /// Field `key`, which must be an array (of `n` entries when n ≥ 0).
  JsonReader array(const char* key, long long n = -1) const;

  // ---- arrays -------------------------------------------------------------------------------
  /// This value must be an array (of `n` entries when n ≥ 0); returns itself.
  const JsonReader& expect_array(long long n = -1) const;
  /// Entries of an array, fields of an object, else 0.
  std::size_t size() const;
  /// Entry i of this array (checked: an array with more than i entries).
  JsonReader at(std::size_t i) const;

  // ---- this value, as one type ----------------------------------------------------------------
  bool is_null() const;
  /// A finite number (an integer is a number too).
  double number() const;
  /// An integer in [lo, hi].
  long long integer(long long lo, long long hi) const;
  /// An integer in [0, 2⁶⁴).
  std::uint64_t count() const;
  std::string string() const;
  bool boolean() const;
  /// A string among `names`; returns its index.
  std::size_t choice(const std::vector<const char*>& names) const;
  /// An array of non-empty, distinct strings (of `n` entries when n ≥ 0).
  std::vector<std::string> names(long long n = -1) const;
  /// An array of finite numbers (of `n` entries when n ≥ 0).
  Eigen::VectorXd numbers(Eigen::Index n = -1) const;

  // ---- the field `key` of this object, as one type (the same checks) ---------------------------
  double number(const char* key) const { return (*this)[key].number(); }
  long long integer(const char* key, long long lo, long long hi) const { return (*this)[key].integer(lo, hi); }
  std::string string(const char* key) const { return (*this)[key].string(); }
  bool boolean(const char* key) const { return (*this)[key].boolean(); }
  std::size_t choice(const char* key, const std::vector<const char*>& names) const {
    return (*this)[key].choice(names);
  }
  std::vector<std::string> names(const char* key, long long n = -1) const { return (*this)[key].names(n); }
  Eigen::VectorXd numbers(const char* key, Eigen::Index n = -1) const { return (*this)[key].numbers(n); }

 private:
  JsonReader(const JsonReader& parent, const nlohmann::json& node, std::string path);
  [[noreturn]] void wrong_type(const std::string& expected) const;

  const nlohmann::json* node_;
  std::string what_, file_, path_;
};

/// Reads and parses the JSON file `path`. Throws tandem::Error "<path>: <what>: cannot open
/// the file" or "<path>: <what>: not valid JSON (truncated or damaged?): <parser message>"
/// (also for a number beyond the doubles, 1E999, which the parser refuses).
nlohmann::json read_json_file(const std::string& path, const std::string& what);

}  // namespace tandem
