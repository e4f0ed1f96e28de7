// The model file: save -> load gives bit-identical predictions, and every damaged file is
// rejected with its own reason (and never crashes).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <nlohmann/json.hpp>

#include "model_fixture.hpp"
#include "tandem/core/error.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/model/bundle_json.hpp"
#include "tandem/model/sequence_filter.hpp"
#include "tandem/model/training.hpp"

using nlohmann::json;
using tandem::test::TempFile;
namespace io = tandem::io;
namespace model = tandem::model;

namespace {

// A human observation sequence: the hand of one shipped demonstration.
Eigen::MatrixXd observations(const model::Bundle& b) {
  const io::Manifest m = io::load_manifest(tandem::test::synthetic_manifest());
  const io::PairedDemonstrations p = io::load_task(m, 0);
  return model::resample(p.human[0], b.period);
}

// Saves the bundle, lets `damage` edit its JSON, and returns the loader's message after the
// "<file>: model file: " that starts every one (core/json_reader.hpp).
template <typename F>
std::string load_error(F&& damage) {
  TempFile f("m.json", "");
  model::save_bundle(tandem::test::small_bundle(), f.path());
  json j = json::parse(tandem::test::read_file(f.path()));
  damage(j);
  std::ofstream(f.path()) << j.dump();
  try {
    model::load_bundle(f.path());
  } catch (const tandem::Error& e) {
    const std::string m = e.what(), head = f.path() + ": model file: ";
    return m.rfind(head, 0) == 0 ? m.substr(head.size()) : "(not in the one format) " + m;
  }
  return "(loaded without error)";
}

// Overwrites double number `index` of a base64 blob with `v`.
void poke(json& blob, size_t index, double v) {
  static const std::string A = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const std::string s = blob.get<std::string>();
  std::vector<unsigned char> bytes;
  for (size_t i = 0; i < s.size(); i += 4) {
    unsigned w = 0;
    int pad = 0;
    for (int k = 0; k < 4; ++k) {
      const char c = s[i + static_cast<size_t>(k)];
      w <<= 6;
      if (c == '=') ++pad; else w |= static_cast<unsigned>(A.find(c));
    }
    bytes.push_back(static_cast<unsigned char>(w >> 16));
    if (pad < 2) bytes.push_back(static_cast<unsigned char>(w >> 8));
    if (pad < 1) bytes.push_back(static_cast<unsigned char>(w));
  }
  std::memcpy(&bytes[index * 8], &v, 8);  // little-endian machine (x86-64)
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    const size_t n = std::min<size_t>(3, bytes.size() - i);
    unsigned w = unsigned(bytes[i]) << 16;
    if (n > 1) w |= unsigned(bytes[i + 1]) << 8;
    if (n > 2) w |= bytes[i + 2];
    out += A[(w >> 18) & 63];
    out += A[(w >> 12) & 63];
    out += n > 1 ? A[(w >> 6) & 63] : '=';
    out += n > 2 ? A[w & 63] : '=';
  }
  blob = out;
}

}  // namespace

TEST(ModelBundle, SaveLoadGivesBitIdenticalPredictions) {
  const model::Bundle& b = tandem::test::small_bundle();
  TempFile f("m.json", "");
  model::save_bundle(b, f.path());
  const model::Bundle l = model::load_bundle(f.path());
  ASSERT_EQ(l.tasks.size(), b.tasks.size());
  EXPECT_EQ(l.robot_dofs, b.robot_dofs);
  EXPECT_EQ(l.robot_dofs.front(), "yumi_joint_1_r");
  EXPECT_EQ(l.provenance.command, b.provenance.command);
  const Eigen::MatrixXd obs = observations(b);
  const Eigen::MatrixXd Sp = 1e-6 * Eigen::MatrixXd::Identity(3, 3);
  for (size_t t = 0; t < b.tasks.size(); ++t) {
    const auto& a = b.tasks[t];
    const auto& c = l.tasks[t];
    EXPECT_TRUE(tandem::test::same_bits(a.filter->f().hyper().log_ell, c.filter->f().hyper().log_ell));
    EXPECT_TRUE(tandem::test::same_bits(a.filter->h().hyper().log_sn, c.filter->h().hyper().log_sn));
    EXPECT_TRUE(tandem::test::same_bits(a.filter->f().chol(0), c.filter->f().chol(0)));
    EXPECT_TRUE(tandem::test::same_bits(a.initial_cov, c.initial_cov));
    const model::FilteredSequence r1 = model::filter_sequence(a, obs, Sp);
    const model::FilteredSequence r2 = model::filter_sequence(c, obs, Sp);
    EXPECT_TRUE(tandem::test::same_bits(r1.mean, r2.mean)) << "task " << a.label;
    EXPECT_TRUE(tandem::test::same_bits(r1.sd, r2.sd));
    EXPECT_TRUE(tandem::test::same_bits(r1.innovation, r2.innovation));
    EXPECT_TRUE(tandem::test::same_bits(r1.log_lik, r2.log_lik));
    EXPECT_EQ(r1.status, r2.status);
  }
  // The file itself is a fixed point: save(load(file)) == file, byte for byte.
  TempFile g("m2.json", "");
  model::save_bundle(l, g.path());
  EXPECT_EQ(tandem::test::read_file(f.path()), tandem::test::read_file(g.path()));
}

TEST(ModelBundle, RecognizerSectionIsHandedOutUnparsed) {
  // The "recognizer" section is the recognise stage's (parsed and checked there, from the same
  // reader: test/recognise/test_bundle_recognizer.cpp); the model's reader checks only that it is
  // null or an object, and leaves it as written.
  const model::Bundle& b = tandem::test::small_bundle();
  const json section = {{"any", "object"}, {"n", 3}};
  const json j = model::bundle_to_json(b, section);
  EXPECT_EQ(j["recognizer"], section);
  const model::Bundle back = model::bundle_from_json(j);
  EXPECT_EQ(model::bundle_to_json(back), model::bundle_to_json(b));
  EXPECT_TRUE(model::bundle_to_json(b)["recognizer"].is_null());  // the default: none
  json not_object = j;
  not_object["recognizer"] = 5;
  EXPECT_THROW(model::bundle_from_json(not_object), tandem::Error);
  // load_bundle reads the bundle of a file with a recognizer; save_bundle writes none.
  TempFile f("m.json", "");
  model::write_model_json(j, f.path());
  const model::Bundle loaded = model::load_bundle(f.path());
  EXPECT_EQ(model::bundle_to_json(loaded), model::bundle_to_json(b));
  EXPECT_THROW(model::bundle_to_json(b, json::array()), tandem::Error);
}

TEST(ModelBundle, DamagedFilesAreRejectedWithTheirReason) {
  struct Case {
    const char* name;
    std::function<void(json&)> damage;
    const char* reason;
  };
  const std::vector<Case> cases = {
      {"wrong format", [](json& j) { j["format"] = "other"; }, "format: not a tandem model file"},
      {"wrong version", [](json& j) { j["schema_version"] = 1; }, "schema_version: version 1 is not supported"},
      {"state dims", [](json& j) { j["dims"]["state"] = 7; }, "dims.state: 7 does not fit 7 joints with a positions+phase+rate+1 style state"},
      {"obs dims", [](json& j) { j["dims"]["observation"] = 2; }, "human.dofs: has 3 entries, expected 2"},
      {"matrix dims", [](json& j) { j["tasks"][0]["f"]["X"]["cols"] = 6; }, "tasks[0].f.X: is"},
      {"gp input dims", [](json& j) { j["tasks"][1]["h"]["d"] = 9; }, "tasks[1].h.d: 9 inputs, but the model's state has 10"},
      {"short blob", [](json& j) { j["tasks"][0]["h"]["beta"]["f64le_base64"] = "AAAAAAAAAAA="; }, "doubles, expected"},
      {"bad base64", [](json& j) { j["tasks"][0]["h"]["beta"]["f64le_base64"] = "@@@@"; }, "not valid base64"},
      {"NaN in data", [](json& j) { poke(j["tasks"][0]["h"]["Y"]["f64le_base64"], 3, std::nan("")); }, "tasks[0].h.Y: contains NaN or Inf"},
      {"Inf in factor", [](json& j) { poke(j["tasks"][0]["f"]["chol"][2]["lower_f64le_base64"], 1, INFINITY); }, "tasks[0].f.chol[2]: contains NaN or Inf"},
      {"NaN scalar (null)", [](json& j) { j["tasks"][0]["f"]["log_sf"][1] = nullptr; }, "tasks[0].f.log_sf[1]: expected a number, got null"},
      {"non-PD factor", [](json& j) { poke(j["tasks"][0]["f"]["chol"][0]["lower_f64le_base64"], 0, -0.5); }, "not a Cholesky factor of a positive definite matrix"},
      {"altered factor", [](json& j) { poke(j["tasks"][1]["h"]["chol"][1]["lower_f64le_base64"], 2, 0.123); }, "stored Cholesky factor does not match"},
      {"altered inverse", [](json& j) { poke(j["tasks"][0]["f"]["inv_gram"][0]["lower_f64le_base64"], 0, 1.0); }, "stored inverse Gram matrix does not match"},
      {"altered data", [](json& j) { poke(j["tasks"][0]["f"]["Y"]["f64le_base64"], 0, 0.3); }, "does not match"},
      {"non-PD initial covariance", [](json& j) { poke(j["tasks"][0]["initial_cov"]["f64le_base64"], 0, -1.0); }, "tasks[0].initial_cov: not positive definite"},
      {"string for number", [](json& j) { j["period_s"] = "0.05"; }, "period_s: expected a number, got string"},
      {"object for array", [](json& j) { j["tasks"] = json::object(); }, "tasks: expected an array, got object"},
      {"number for string", [](json& j) { j["tasks"][0]["label"] = 3; }, "tasks[0].label: expected a string, got number"},
      {"float for integer", [](json& j) { j["tasks"][0]["f"]["n"] = 30.5; }, "tasks[0].f.n: expected an integer, got number"},
      {"array for object", [](json& j) { j["dims"] = json::array(); }, "dims: expected an object, got array"},
      {"number for recognizer", [](json& j) { j["recognizer"] = 7; }, "recognizer: expected null or an object, got number"},
      {"unknown field", [](json& j) { j["tasks"][0]["f"]["colour"] = "red"; }, "tasks[0].f.colour: unknown field"},
      {"missing field", [](json& j) { j["tasks"][0].erase("h"); }, "tasks[0].h: required field missing"},
      {"duplicate joint", [](json& j) { j["robot"]["joints"][1] = j["robot"]["joints"][0]; }, "robot.joints[1]: \"yumi_joint_1_r\" appears twice"},
      {"names mismatch", [](json& j) { j["tasks"][0]["h"]["outputs"][0] = "hand_w"; }, "tasks[0].h.outputs: names do not match"},
      {"state names", [](json& j) { j["state_names"][0] = "q1"; }, "state_names: do not match"},
      {"duplicate task", [](json& j) { j["tasks"][1]["label"] = j["tasks"][0]["label"]; }, "appears twice"},
      {"hyper out of range", [](json& j) { j["tasks"][0]["h"]["log_sn"][0] = 1e3; }, "out of range"},
      {"phase flag type", [](json& j) { j["state_layout"]["phase"] = 1; }, "state_layout.phase: expected true or false, got number"},
      {"style out of range", [](json& j) { j["state_layout"]["style"] = 17; }, "state_layout.style: must be in [0, 16], got 17"},
      {"unknown target kind", [](json& j) { j["tasks"][0]["targets"][0] = "jerk"; }, "tasks[0].targets[0]: must be \"delta\", \"absolute\" or \"advance\", got \"jerk\""},
      {"advance without rate", [](json& j) { j["tasks"][0]["targets"][9] = "advance"; }, "tasks[0].targets[9]: \"advance\" needs the phase rate"},
      {"noise inflation below 1", [](json& j) { j["tasks"][1]["noise_inflation"] = 0.5; }, "tasks[1].noise_inflation: must be >= 1"},
      {"negative rate walk", [](json& j) { j["tasks"][0]["rate_walk"] = -0.2; }, "tasks[0].rate_walk: must be in [0, 10]"},
      {"NIS scale above 1", [](json& j) { j["tasks"][0]["nis_scale"] = 2.0; }, "tasks[0].nis_scale: must be in [0.001, 1]"},
      {"novelty autocorrelation 1", [](json& j) { j["tasks"][0]["novelty_noise"]["autocorrelation"] = 1.0; },
       "tasks[0].novelty_noise.autocorrelation: must be in [0, 0.999]"},
      {"novelty variance 0", [](json& j) { j["tasks"][1]["novelty_noise"]["variance"] = 0.0; },
       "tasks[1].novelty_noise.variance: must be in (0, 1e6]"},
      {"novelty noise field", [](json& j) { j["tasks"][1]["novelty_noise"]["lag"] = 1; }, "tasks[1].novelty_noise.lag: unknown field"},
      {"unknown top-level field", [](json& j) { j["colour"] = "red"; }, "colour: unknown field"},
      {"missing version", [](json& j) { j.erase("schema_version"); }, "schema_version: required field missing"},
      {"integer beyond 64 bits signed", [](json& j) { j["tasks"][0]["f"]["n"] = 18446744073709551615ULL; },
       "tasks[0].f.n: must be in [1, 100000], got 18446744073709551615"},
      {"negative integer", [](json& j) { j["dims"]["joints"] = -7; }, "dims.joints: must be in [1, 10000], got -7"},
      {"negative byte count", [](json& j) { j["provenance"]["inputs"][0]["bytes"] = -1; },
       "provenance.inputs[0].bytes: must be >= 0, got -1"},
      {"text in a vector", [](json& j) { j["tasks"][1]["initial_mean"][2] = "0.1"; },
       "tasks[1].initial_mean[2]: expected a number, got string"},
      {"empty name", [](json& j) { j["human"]["dofs"][1] = ""; }, "human.dofs[1]: must be a non-empty name"},
  };
  for (const Case& c : cases) {
    const std::string msg = load_error(c.damage);
    EXPECT_NE(msg.find(c.reason), std::string::npos) << c.name << ": " << msg;
  }
}

// noise_inflation is optional (files written before it load, with κ = 1); it is informative:
// h's stored noise already holds it, so the filter is the same.
TEST(ModelBundle, NoiseInflationIsOptionalAndInformative) {
  const model::Bundle& b = tandem::test::small_bundle();
  TempFile f("m.json", "");
  model::save_bundle(b, f.path());
  json j = json::parse(tandem::test::read_file(f.path()));
  for (size_t t = 0; t < b.tasks.size(); ++t) {
    EXPECT_GE(b.tasks[t].noise_inflation, 1.0);
    EXPECT_EQ(j["tasks"][t].contains("noise_inflation"), b.tasks[t].noise_inflation != 1.0);
    j["tasks"][t].erase("noise_inflation");
    EXPECT_EQ(j["tasks"][t]["targets"][7], "advance");  // the phase advances by its rate
  }
  TempFile g("old.json", j.dump());
  const model::Bundle old = model::load_bundle(g.path());
  for (size_t t = 0; t < b.tasks.size(); ++t) {
    EXPECT_EQ(old.tasks[t].noise_inflation, 1.0);
    EXPECT_EQ(old.tasks[t].filter->h().hyper().log_sn, b.tasks[t].filter->h().hyper().log_sn);
  }
}

// rate_walk (the phase rate's random walk, TrainOptions::rate_noise) is written by training by
// default and optional on load: a file without it (written before it) loads as a constant rate
// with f unchanged, since f's rate noise holds the walk.
TEST(ModelBundle, RateWalkIsOptionalAndInformative) {
  const model::Bundle& b = tandem::test::small_bundle();
  const int ir = b.layout.rate_index();
  ASSERT_GE(ir, 0);
  EXPECT_NEAR(model::rate_walk_step_sd(0.2, 0.01), 0.2 * 0.01 * 0.1, 1e-15);  // X ρ̄ √ρ̄
  TempFile f("m.json", "");
  model::save_bundle(b, f.path());
  json j = json::parse(tandem::test::read_file(f.path()));
  for (size_t t = 0; t < b.tasks.size(); ++t) {
    EXPECT_EQ(b.tasks[t].rate_walk, model::kDefaultRateWalk);
    EXPECT_EQ(j["tasks"][t]["rate_walk"], model::kDefaultRateWalk);
    const double rbar = b.tasks[t].initial_mean(ir), sd = std::exp(b.tasks[t].filter->f().hyper().log_sn(ir));
    EXPECT_NEAR(sd / model::rate_walk_step_sd(model::kDefaultRateWalk, rbar), 1.0, 0.25);  // m_0's vs the pool's ρ̄
    j["tasks"][t].erase("rate_walk");
  }
  TempFile g("old.json", j.dump());
  const model::Bundle old = model::load_bundle(g.path());
  for (size_t t = 0; t < b.tasks.size(); ++t) {
    EXPECT_EQ(old.tasks[t].rate_walk, 0.0);
    EXPECT_EQ(old.tasks[t].filter->f().hyper().log_sn, b.tasks[t].filter->f().hyper().log_sn);
  }
}

// nis_scale (the innovation gate's scale, from training's calibration folds) round-trips and is
// optional: a file without it (written before the gate) loads with scale 1.
TEST(ModelBundle, NisScaleIsOptionalAndRoundTrips) {
  model::Bundle b = tandem::test::small_bundle();
  b.tasks[0].nis_scale = 0.04;
  TempFile f("m.json", "");
  model::save_bundle(b, f.path());
  json j = json::parse(tandem::test::read_file(f.path()));
  EXPECT_EQ(j["tasks"][0]["nis_scale"], 0.04);
  const model::Bundle back = model::load_bundle(f.path());
  EXPECT_EQ(back.tasks[0].nis_scale, 0.04);
  for (size_t t = 0; t < b.tasks.size(); ++t) j["tasks"][t].erase("nis_scale");
  TempFile g("old.json", j.dump());
  const model::Bundle old = model::load_bundle(g.path());
  for (const auto& t : old.tasks) EXPECT_EQ(t.nis_scale, 1.0);
}

// The novelty monitor's noise (from the same folds) round-trips and is optional: a file
// without it loads as "not measured" (0, 0: the monitor's margin assumes independent χ²).
TEST(ModelBundle, NoveltyNoiseIsOptionalAndRoundTrips) {
  model::Bundle b = tandem::test::small_bundle();
  b.tasks[1].novelty_variance = 7.5;
  b.tasks[1].novelty_autocorrelation = 0.9;
  TempFile f("m.json", "");
  model::save_bundle(b, f.path());
  json j = json::parse(tandem::test::read_file(f.path()));
  EXPECT_EQ(j["tasks"][1]["novelty_noise"]["variance"], 7.5);
  const model::Bundle back = model::load_bundle(f.path());
  EXPECT_EQ(back.tasks[1].novelty_variance, 7.5);
  EXPECT_EQ(back.tasks[1].novelty_autocorrelation, 0.9);
  for (size_t t = 0; t < b.tasks.size(); ++t) j["tasks"][t].erase("novelty_noise");
  TempFile g("old.json", j.dump());
  const model::Bundle old = model::load_bundle(g.path());
  for (const auto& t : old.tasks) EXPECT_EQ(t.novelty_variance, 0.0);
}

// The progressive update is optional in the file: absent = the plain update (older files);
// saved and loaded when set; bad values are refused with their field.
TEST(ModelBundle, ProgressiveUpdateIsOptionalAndRoundTrips) {
  model::Bundle b = tandem::test::small_bundle();
  TempFile f("m.json", "");
  model::save_bundle(b, f.path());
  json j = json::parse(tandem::test::read_file(f.path()));
  EXPECT_FALSE(j["tasks"][0].contains("progressive_update"));
  EXPECT_FALSE(model::load_bundle(f.path()).tasks[0].filter->progressive().on());
  auto fm = std::make_shared<tandem::filter::GpAdfModel>(*b.tasks[0].filter);
  fm->set_progressive(tandem::filter::ProgressiveUpdate{4, 2.5});
  b.tasks[0].filter = fm;
  TempFile g("p.json", "");
  model::save_bundle(b, g.path());
  const model::Bundle back = model::load_bundle(g.path());
  EXPECT_EQ(back.tasks[0].filter->progressive().max_steps, 4);
  EXPECT_EQ(back.tasks[0].filter->progressive().ratio, 2.5);
  EXPECT_FALSE(back.tasks[1].filter->progressive().on());
  json k = json::parse(tandem::test::read_file(g.path()));
  for (const auto& [field, value] : std::vector<std::pair<std::string, json>>{
           {"max_steps", 0}, {"max_steps", 65}, {"max_steps", 2.5}, {"ratio", 0.0}, {"ratio", "x"}}) {
    json d = k;
    d["tasks"][0]["progressive_update"][field] = value;
    TempFile h("d.json", d.dump());
    try {
      model::load_bundle(h.path());
      ADD_FAILURE() << field << " = " << value.dump() << " loaded";
    } catch (const tandem::Error& e) {
      EXPECT_NE(std::string(e.what()).find("progressive_update." + field), std::string::npos) << e.what();
    }
  }
  json u = k;
  u["tasks"][0]["progressive_update"]["extra"] = 1;
  TempFile h("u.json", u.dump());
  EXPECT_THROW(model::load_bundle(h.path()), tandem::Error);
}

// Rate modes (the IMM over the rate's walk) are optional in the file: absent = one filter;
// saved and loaded bit for bit when set; bad values are refused with their field, and a file
// whose state has no phase rate cannot have them.
TEST(ModelBundle, RateModesAreOptionalAndRoundTrip) {
  model::Bundle b = tandem::test::small_bundle();
  const int ir = b.layout.rate_index();
  ASSERT_GE(ir, 0);
  TempFile f("m.json", "");
  model::save_bundle(b, f.path());
  EXPECT_FALSE(json::parse(tandem::test::read_file(f.path()))["tasks"][0].contains("rate_modes"));
  EXPECT_FALSE(model::load_bundle(f.path()).tasks[0].filter->rate_modes().on());
  auto fm = std::make_shared<tandem::filter::GpAdfModel>(*b.tasks[0].filter);
  const tandem::filter::RateModes rm = model::two_rate_modes(ir, b.tasks[0].initial_mean(ir), 0.2, 1.5, 1.0, 4.0);
  fm->set_rate_modes(rm);
  b.tasks[0].filter = fm;
  TempFile g("r.json", "");
  model::save_bundle(b, g.path());
  const model::Bundle back = model::load_bundle(g.path());
  const tandem::filter::RateModes& r = back.tasks[0].filter->rate_modes();
  EXPECT_EQ(r.count, 2);
  EXPECT_EQ(r.rate_index, ir);
  EXPECT_EQ(r.extra_var, rm.extra_var);
  EXPECT_EQ(r.transition, rm.transition);
  EXPECT_EQ(r.initial, rm.initial);
  EXPECT_EQ(r.walk, rm.walk);
  EXPECT_FALSE(back.tasks[1].filter->rate_modes().on());
  json k = json::parse(tandem::test::read_file(g.path()));
  const std::vector<std::pair<std::string, json>> bad{
      {"extra_var", json::array({0.0, -1e-6})}, {"extra_var", json::array({0.0})},
      {"transition", json::array({json::array({0.5, 0.6}), json::array({0.1, 0.9})})},
      {"initial", json::array({0.9, 0.9})}, {"walks", "x"}, {"extra", 1}};
  for (const auto& [field, value] : bad) {
    json d = k;
    d["tasks"][0]["rate_modes"][field] = value;
    TempFile h("d.json", d.dump());
    try {
      model::load_bundle(h.path());
      ADD_FAILURE() << field << " = " << value.dump() << " loaded";
    } catch (const tandem::Error& e) {
      EXPECT_NE(std::string(e.what()).find("rate_modes"), std::string::npos) << e.what();
    }
  }
}

// The jump test's step limit (docs/filter.md "Jump test"): training writes the largest change of
// each human channel between consecutive steps of the demonstrations (here analytic ones, whose
// steps are known in closed form); the file round-trips it bit for bit, files without it load
// with no jump test, and a bad value is refused.
TEST(ModelBundle, ObservationStepLimitIsTheDemonstrationsLargestStepAndRoundTrips) {
  const double period = 0.05;
  std::vector<io::Demonstration> H, Q;
  double largest = 0.0;
  for (int r = 0; r < 3; ++r) {
    const double a = 0.2 + 0.1 * r;
    const int n = 31 + 6 * r;
    for (int k = 0; k + 1 < n; ++k)
      largest = std::max(largest, std::abs(a * (std::sin(M_PI * (k + 1) / (n - 1)) - std::sin(M_PI * k / (n - 1)))));
    for (bool human : {true, false}) (human ? H : Q).push_back(tandem::test::analytic_demo(a, n, period, human));
  }
  const model::TaskModel tm = model::train_task("amp", H, Q, period, tandem::test::small_train_options());
  ASSERT_EQ(tm.filter->observation_step_limit().size(), 1);
  EXPECT_NEAR(tm.filter->observation_step_limit()(0), largest, 1e-12);

  const model::Bundle& b = tandem::test::small_bundle();
  ASSERT_EQ(b.tasks[0].filter->observation_step_limit().size(), 3);
  TempFile f("m.json", "");
  model::save_bundle(b, f.path());
  const model::Bundle back = model::load_bundle(f.path());
  for (size_t t = 0; t < b.tasks.size(); ++t)
    EXPECT_TRUE(tandem::test::same_bits(back.tasks[t].filter->observation_step_limit(),
                                        b.tasks[t].filter->observation_step_limit()));
  json k = json::parse(tandem::test::read_file(f.path()));
  json old = k;
  old["tasks"][0].erase("observation_step_limit");
  TempFile o("o.json", old.dump());
  EXPECT_EQ(model::load_bundle(o.path()).tasks[0].filter->observation_step_limit().size(), 0);
  for (const json& value : {json::array({0.1, 0.0, 0.1}), json::array({0.1, 0.1}), json::array({0.1, -1.0, 0.1}),
                            json("x")}) {
    json d = k;
    d["tasks"][0]["observation_step_limit"] = value;
    TempFile h("d.json", d.dump());
    try {
      model::load_bundle(h.path());
      ADD_FAILURE() << value.dump() << " loaded";
    } catch (const tandem::Error& e) {
      EXPECT_NE(std::string(e.what()).find("observation_step_limit"), std::string::npos) << e.what();
    }
  }
}

// f's advanced inputs are optional in the file: absent = f reads ξ_{k−1} (older files); saved
// and loaded as set (training sets them by default), with bit-identical predictions either way;
// a non-boolean value is refused.
TEST(ModelBundle, AdvancedInputsAreOptionalAndRoundTrip) {
  model::Bundle b = tandem::test::small_bundle();
  const tandem::filter::GpAdfModel& fm = *b.tasks[0].filter;
  ASSERT_TRUE(fm.has_advance());
  EXPECT_TRUE(fm.advanced_inputs());  // TrainOptions::joints_at_advanced_phase (default)
  b.tasks[0].filter = std::make_shared<const tandem::filter::GpAdfModel>(
      std::make_shared<const tandem::gp::GpModel>(fm.f()), std::make_shared<const tandem::gp::GpModel>(fm.h()),
      fm.targets(), false);
  TempFile g("a.json", "");
  model::save_bundle(b, g.path());
  const model::Bundle back = model::load_bundle(g.path());
  EXPECT_FALSE(back.tasks[0].filter->advanced_inputs());
  EXPECT_TRUE(back.tasks[1].filter->advanced_inputs());
  for (int t = 0; t < 2; ++t) {
    const model::TaskModel& x = b.tasks[static_cast<size_t>(t)];
    const model::TaskModel& y = back.tasks[static_cast<size_t>(t)];
    const int D = x.filter->state_dim();
    tandem::filter::GpAdfWorkspace w1(*x.filter), w2(*y.filter);
    Eigen::VectorXd m1(D), m2(D);
    Eigen::MatrixXd P1(D, D), P2(D, D);
    ASSERT_TRUE(tandem::filter::predict(*x.filter, w1, x.initial_mean, x.initial_cov, m1, P1).ok());
    ASSERT_TRUE(tandem::filter::predict(*y.filter, w2, y.initial_mean, y.initial_cov, m2, P2).ok());
    EXPECT_EQ(m1, m2) << "task " << t;
    EXPECT_EQ(P1, P2) << "task " << t;
  }
  json k = json::parse(tandem::test::read_file(g.path()));
  EXPECT_FALSE(k["tasks"][0].contains("f_advanced_inputs"));
  EXPECT_EQ(k["tasks"][1]["f_advanced_inputs"], true);
  k["tasks"][1]["f_advanced_inputs"] = "yes";
  TempFile h("d.json", k.dump());
  try {
    model::load_bundle(h.path());
    ADD_FAILURE() << "a string f_advanced_inputs loaded";
  } catch (const tandem::Error& e) {
    EXPECT_NE(std::string(e.what()).find("f_advanced_inputs"), std::string::npos) << e.what();
  }
}

TEST(ModelBundle, TruncatedAndEmptyFilesAreRejected) {
  TempFile f("m.json", "");
  model::save_bundle(tandem::test::small_bundle(), f.path());
  const std::string text = tandem::test::read_file(f.path());
  for (const size_t keep : {size_t(0), size_t(1), text.size() / 3, text.size() - 3}) {
    TempFile g("t.json", text.substr(0, keep));
    try {
      model::load_bundle(g.path());
      ADD_FAILURE() << "a file truncated to " << keep << " bytes loaded";
    } catch (const tandem::Error& e) {
      EXPECT_NE(std::string(e.what()).find("not valid JSON (truncated or damaged?)"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(model::load_bundle("/nonexistent/model.json"), tandem::Error);
}

TEST(ModelBundle, DoublesRoundTripExactlyThroughJsonNumbers) {
  // Scalars (hyper-parameters) are JSON numbers: the shortest text that reads back exactly.
  const double values[] = {0.1, 1.0 / 3.0, -2.718281828459045, 5e-324, 1.7976931348623157e308,
                           std::nextafter(1.0, 2.0), -0.0};
  for (double v : values) {
    const double back = json::parse(json(v).dump()).get<double>();
    EXPECT_EQ(std::memcmp(&v, &back, 8), 0) << v;
  }
}
