// The strict JSON reader shared by the model file, the recognizer, the manifest and the tandemd
// config: the one message format, every type rule (no conversion, finite numbers, integers
// checked against the whole JSON value), unknown and missing fields; and base64 against the
// RFC 4648 test vectors.
#include <gtest/gtest.h>

#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "tandem/core/base64.hpp"
#include "tandem/core/error.hpp"
#include "tandem/core/json_reader.hpp"
#include "test_util.hpp"

using nlohmann::json;
using tandem::JsonReader;

namespace {
// The message of the tandem::Error that `f` throws ("(no error)" if none, "(other)" if another type).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const tandem::Error& e) {
    return e.what();
  } catch (...) {
    return "(other)";
  }
  return "(no error)";
}
}  // namespace

TEST(JsonReader, OneMessageFormatWithAndWithoutAFile) {
  const json j = json::parse(R"({"tasks": [{"f": {"n": 2.5}}]})");
  const JsonReader mem(j, "model file"), file(j, "model file", "/tmp/m.json");
  EXPECT_EQ(error_of([&] { mem["tasks"].at(0)["f"].integer("n", 1, 10); }),
            "model file: tasks[0].f.n: expected an integer, got number");
  EXPECT_EQ(error_of([&] { file["tasks"].at(0)["f"].integer("n", 1, 10); }),
            "/tmp/m.json: model file: tasks[0].f.n: expected an integer, got number");
  EXPECT_EQ(error_of([&] { file.fail("bad"); }), "/tmp/m.json: model file: (top level): bad");
  EXPECT_EQ(file["tasks"].at(0)["f"].path(), "tasks[0].f");
  EXPECT_EQ(error_of([&] { mem.fail_field("period", "must be > 0"); }), "model file: period: must be > 0");
  EXPECT_EQ(error_of([&] { mem["tasks"].fail_field("x", "y"); }), "model file: tasks.x: y");
}

TEST(JsonReader, FieldsAreDeclaredUnknownOnesAndMissingOnesRefused) {
  const json j = json::parse(R"({"a": 1, "b": {"c": true, "colour": "red"}})");
  const JsonReader r(j, "doc");
  EXPECT_EQ(error_of([&] { r.only({"a", "b"}); }), "(no error)");
  EXPECT_EQ(error_of([&] { r.only({"a"}); }), "doc: b: unknown field");
  EXPECT_EQ(error_of([&] { r.only({"a"}, {"b"}); }), "(no error)");
  EXPECT_EQ(error_of([&] { r.only({"a", "z", "b", "y"}); }), "doc: z: required field missing");  // the first missing
  EXPECT_EQ(error_of([&] { r["b"].only({"c"}); }), "doc: b.colour: unknown field");
  EXPECT_EQ(error_of([&] { r["q"]; }), "doc: q: required field missing");
  EXPECT_EQ(error_of([&] { r["a"].only({}); }), "doc: a: expected an object, got number");
  EXPECT_EQ(error_of([&] { r["a"]["x"]; }), "doc: a: expected an object, got number");
  EXPECT_EQ(error_of([&] { r.object("a"); }), "doc: a: expected an object, got number");
  EXPECT_TRUE(r.has("a"));
  EXPECT_FALSE(r.has("z"));
  EXPECT_FALSE(r["a"].has("a"));  // not an object: nothing to have
}

TEST(JsonReader, EveryValueIsReadAsOneTypeWithoutConversion) {
  const json j = json::parse(
      R"({"i": 3, "f": 3.0, "s": "3", "t": true, "n": null, "neg": -4, "big": 18446744073709551615,
          "huge": 9223372036854775807, "a": [1, 2], "o": {}})");
  const JsonReader r(j, "doc");
  EXPECT_EQ(r.number("i"), 3.0);  // an integer is a number
  EXPECT_EQ(r.number("f"), 3.0);
  EXPECT_EQ(error_of([&] { r.number("s"); }), "doc: s: expected a number, got string");
  EXPECT_EQ(error_of([&] { r.number("n"); }), "doc: n: expected a number, got null");
  EXPECT_EQ(error_of([&] { r.number("t"); }), "doc: t: expected a number, got boolean");
  EXPECT_EQ(r.integer("i", 0, 5), 3);
  EXPECT_EQ(error_of([&] { r.integer("f", 0, 5); }), "doc: f: expected an integer, got number");
  EXPECT_EQ(error_of([&] { r.integer("i", 4, 5); }), "doc: i: must be in [4, 5], got 3");
  EXPECT_EQ(error_of([&] { r.integer("neg", 0, 5); }), "doc: neg: must be in [0, 5], got -4");
  // 2⁶⁴ − 1 is out of every int range: never wrapped to −1 (nlohmann's get<long long> would).
  EXPECT_EQ(error_of([&] { r.integer("big", -5, 5); }), "doc: big: must be in [-5, 5], got 18446744073709551615");
  const long long kMax = std::numeric_limits<long long>::max();
  EXPECT_EQ(r.integer("huge", 0, kMax), kMax);
  EXPECT_EQ(r["big"].count(), std::numeric_limits<std::uint64_t>::max());
  EXPECT_EQ(r["i"].count(), 3u);
  EXPECT_EQ(error_of([&] { r["neg"].count(); }), "doc: neg: must be >= 0, got -4");
  EXPECT_EQ(error_of([&] { r["f"].count(); }), "doc: f: expected a non-negative integer, got number");
  EXPECT_EQ(r.string("s"), "3");
  EXPECT_EQ(error_of([&] { r.string("i"); }), "doc: i: expected a string, got number");
  EXPECT_TRUE(r.boolean("t"));
  EXPECT_EQ(error_of([&] { r.boolean("i"); }), "doc: i: expected true or false, got number");
  EXPECT_TRUE(r["n"].is_null());
  EXPECT_EQ(error_of([&] { r.array("o"); }), "doc: o: expected an array, got object");
  EXPECT_EQ(error_of([&] { r.array("a", 3); }), "doc: a: has 2 entries, expected 3");
  EXPECT_EQ(error_of([&] { r.array("i", 3); }), "doc: i: expected an array of 3 entries, got number");
  EXPECT_EQ(error_of([&] { r["a"].at(2); }), "doc: a: has 2 entries, entry 2 is missing");
  EXPECT_EQ(r["a"].size(), 2u);
  EXPECT_EQ(r["a"].at(1).path(), "a[1]");
}

TEST(JsonReader, NumbersMustBeFinite) {
  json j = json::parse(R"({"v": [0.5, 1, -2e300]})");
  const JsonReader r(j, "doc");
  const Eigen::VectorXd v = r.numbers("v", 3);
  EXPECT_EQ(v, Eigen::Vector3d(0.5, 1.0, -2e300));
  EXPECT_EQ(error_of([&] { r.numbers("v", 2); }), "doc: v: has 3 entries, expected 2");
  j["v"][1] = std::numeric_limits<double>::quiet_NaN();  // only from memory: JSON text has no NaN
  EXPECT_EQ(error_of([&] { r.numbers("v"); }), "doc: v[1]: must be finite");
  j["v"][1] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(error_of([&] { r["v"].at(1).number(); }), "doc: v[1]: must be finite");
  j["v"][1] = "x";
  EXPECT_EQ(error_of([&] { r.numbers("v"); }), "doc: v[1]: expected a number, got string");
}

TEST(JsonReader, ChoicesAndNames) {
  const json j = json::parse(R"({"c": "jerk", "n": ["a", "b", "a"], "e": ["a", ""], "k": ["x", "y"]})");
  const JsonReader r(j, "doc");
  EXPECT_EQ(error_of([&] { r.choice("c", {"delta"}); }), "doc: c: must be \"delta\", got \"jerk\"");
  EXPECT_EQ(error_of([&] { r.choice("c", {"pose", "tick"}); }), "doc: c: must be \"pose\" or \"tick\", got \"jerk\"");
  EXPECT_EQ(error_of([&] { r.choice("c", {"a", "b", "c"}); }), "doc: c: must be \"a\", \"b\" or \"c\", got \"jerk\"");
  EXPECT_EQ(r.choice("c", {"delta", "jerk"}), 1u);
  EXPECT_EQ(error_of([&] { r.names("n"); }), "doc: n[2]: \"a\" appears twice");
  EXPECT_EQ(error_of([&] { r.names("e"); }), "doc: e[1]: must be a non-empty name");
  EXPECT_EQ(error_of([&] { r.names("k", 3); }), "doc: k: has 2 entries, expected 3");
  EXPECT_EQ(r.names("k"), (std::vector<std::string>{"x", "y"}));
}

TEST(JsonReader, FilesThatCannotBeReadOrParsed) {
  EXPECT_EQ(error_of([] { tandem::read_json_file("/nonexistent/x.json", "manifest"); }),
            "/nonexistent/x.json: manifest: cannot open the file");
  for (const char* text : {"", "{\"a\": ", "{\"a\": 1E999}", "[1, 2,]"}) {
    tandem::test::TempFile f("x.json", text);
    const std::string e = error_of([&] { tandem::read_json_file(f.path(), "tandemd config"); });
    EXPECT_EQ(e.rfind(f.path() + ": tandemd config: not valid JSON (truncated or damaged?): ", 0), 0u) << e;
  }
  tandem::test::TempFile ok("x.json", "{\"a\": [1]}");
  EXPECT_EQ(tandem::read_json_file(ok.path(), "x"), json::parse("{\"a\": [1]}"));
}

TEST(Base64, Rfc4648TestVectorsAndRejections) {
  const std::pair<const char*, const char*> vectors[] = {{"", ""},         {"f", "Zg=="},         {"fo", "Zm8="},
                                                         {"foo", "Zm9v"},  {"foob", "Zm9vYg=="},  {"fooba", "Zm9vYmE="},
                                                         {"foobar", "Zm9vYmFy"}};
  for (const auto& [plain, coded] : vectors) {
    const std::string p = plain;
    const std::vector<unsigned char> bytes(p.begin(), p.end());
    EXPECT_EQ(tandem::to_base64(bytes), coded);
    std::vector<unsigned char> back;
    ASSERT_TRUE(tandem::from_base64(coded, back)) << coded;
    EXPECT_EQ(back, bytes);
  }
  std::vector<unsigned char> out;
  for (const char* bad : {"Zg=", "Zg=a", "Z===", "Zm9v@A==", "Zg==Zm8="}) EXPECT_FALSE(tandem::from_base64(bad, out)) << bad;
}
