#include "tandem/recognise/recognizer_json.hpp"

#include <cmath>
#include <string>

#include "tandem/core/error.hpp"

namespace tandem::recognise {
namespace {

using nlohmann::json;

const char* unit_name(WindowUnit u) { return u == WindowUnit::seconds ? "seconds" : "fraction"; }
const char* approx_name(ProbabilityApprox a) {
  return a == ProbabilityApprox::probit ? "probit" : "mackay";
}

json vec(const Eigen::VectorXd& v) { return json(std::vector<double>(v.data(), v.data() + v.size())); }

[[noreturn]] void fail(const std::string& path, const std::string& why) {
  throw Error("recognizer JSON: " + path + ": " + why);
}

const json& field(const json& j, const std::string& path, const char* key) {
  if (!j.is_object()) fail(path, "must be an object");
  auto it = j.find(key);
  if (it == j.end()) fail(path, std::string("missing field '") + key + "'");
  return *it;
}

double number(const json& j, const std::string& path) {
  if (!j.is_number()) fail(path, "must be a number");
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(path, "must be finite");
  return v;
}

int integer(const json& j, const std::string& path) {
  if (!j.is_number_integer()) fail(path, "must be an integer");
  const auto v = j.get<long long>();
  if (v < -1000000000LL || v > 1000000000LL) fail(path, "integer out of range");
  return static_cast<int>(v);
}

bool boolean(const json& j, const std::string& path) {
  if (!j.is_boolean()) fail(path, "must be true or false");
  return j.get<bool>();
}

std::string text(const json& j, const std::string& path) {
  if (!j.is_string()) fail(path, "must be a string");
  return j.get<std::string>();
}

Eigen::VectorXd vector_of(const json& j, const std::string& path, Eigen::Index n) {
  if (!j.is_array()) fail(path, "must be an array");
  if (n >= 0 && static_cast<Eigen::Index>(j.size()) != n)
    fail(path, "must have " + std::to_string(n) + " entries, has " + std::to_string(j.size()));
  Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
  for (size_t i = 0; i < j.size(); ++i)
    v(static_cast<Eigen::Index>(i)) = number(j[i], path + "[" + std::to_string(i) + "]");
  return v;
}

// Unknown fields are rejected, as everywhere in the model file (a misspelt field would
// otherwise be silently ignored).
void no_other_fields(const json& j, const std::string& path, std::initializer_list<const char*> keys) {
  if (!j.is_object()) fail(path, "must be an object");
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool known = false;
    for (const char* k : keys) known = known || it.key() == k;
    if (!known) fail(path, "unknown field '" + it.key() + "'");
  }
}

}  // namespace

void to_json(nlohmann::json& j, const TaskRecognizer& m) {
  const FeatureWindow& w = m.window();
  const Eigen::MatrixXd& X = m.training_features();
  json rows = json::array();
  for (Eigen::Index i = 0; i < X.rows(); ++i) rows.push_back(vec(X.row(i).transpose()));
  json tasks = json::array();
  for (Eigen::Index i = 0; i < m.training_tasks().size(); ++i) tasks.push_back(m.training_tasks()(i));
  json classifiers = json::array();
  for (int c = 0; c < m.tasks(); ++c) {
    const LaplaceGpc& g = m.classifier(c);
    json chol = json::array();
    for (int i = 0; i < g.n(); ++i) chol.push_back(vec(g.mode().chol_b.row(i).head(i + 1).transpose()));
    classifiers.push_back({{"task", m.task_names()[static_cast<size_t>(c)]},
                           {"log_ell", vec(g.hyper().log_ell)},
                           {"log_sf", g.hyper().log_sf},
                           {"mode", vec(g.mode().phi)},
                           {"chol_b", chol},
                           {"log_evidence", g.mode().log_evidence}});
  }
  j = json{{"format", kRecognizerFormat},
           {"version", kRecognizerVersion},
           {"tasks", m.task_names()},
           {"features",
            {{"channels", w.channels},
             {"points", w.points},
             {"path_length", w.path_length},
             {"relative_to_start", w.relative_to_start},
             {"min_step", w.min_step},
             {"unit", unit_name(w.unit)},
             {"length", w.length},
             {"path_quantile", w.path_quantile},
             {"nominal_seconds", w.nominal_seconds},
             {"typical_duration", w.typical_duration}}},
           {"decision",
            {{"threshold", m.rule().threshold},
             {"release", m.rule().release},
             {"min_progress", m.rule().min_progress}}},
           {"probability_approx", approx_name(m.approx())},
           {"training", {{"features", rows}, {"task", tasks}}},
           {"classifiers", classifiers}};
}

TaskRecognizer recognizer_from_json(const nlohmann::json& j) {
  const std::string root = "$";
  if (!j.is_object()) fail(root, "must be an object");
  if (text(field(j, root, "format"), "$.format") != kRecognizerFormat)
    fail("$.format", std::string("must be \"") + kRecognizerFormat + "\"");
  const int version = integer(field(j, root, "version"), "$.version");
  if (version != kRecognizerVersion)
    fail("$.version", "unsupported version " + std::to_string(version) + " (this build reads " +
                          std::to_string(kRecognizerVersion) + ")");

  const json& jt = field(j, root, "tasks");
  if (!jt.is_array()) fail("$.tasks", "must be an array of names");
  if (jt.empty()) fail("$.tasks", "the model has no tasks");
  std::vector<std::string> names;
  for (size_t c = 0; c < jt.size(); ++c) names.push_back(text(jt[c], "$.tasks[" + std::to_string(c) + "]"));
  const int C = static_cast<int>(names.size());

  const json& jf = field(j, root, "features");
  const std::string fp = "$.features";
  no_other_fields(jf, fp, {"channels", "points", "path_length", "relative_to_start", "min_step", "unit",
                           "length", "path_quantile", "nominal_seconds", "typical_duration"});
  FeatureWindow w;
  w.channels = integer(field(jf, fp, "channels"), fp + ".channels");
  w.points = integer(field(jf, fp, "points"), fp + ".points");
  w.path_length = number(field(jf, fp, "path_length"), fp + ".path_length");
  w.relative_to_start = boolean(field(jf, fp, "relative_to_start"), fp + ".relative_to_start");
  w.min_step = number(field(jf, fp, "min_step"), fp + ".min_step");
  const std::string unit = text(field(jf, fp, "unit"), fp + ".unit");
  if (unit == "seconds") w.unit = WindowUnit::seconds;
  else if (unit == "fraction") w.unit = WindowUnit::fraction;
  else fail(fp + ".unit", "must be \"seconds\" or \"fraction\", got \"" + unit + "\"");
  w.length = number(field(jf, fp, "length"), fp + ".length");
  w.path_quantile = number(field(jf, fp, "path_quantile"), fp + ".path_quantile");
  w.nominal_seconds = number(field(jf, fp, "nominal_seconds"), fp + ".nominal_seconds");
  w.typical_duration = number(field(jf, fp, "typical_duration"), fp + ".typical_duration");
  std::string why = w.validate();
  if (!why.empty()) fail(fp, why);

  const json& jd = field(j, root, "decision");
  no_other_fields(jd, "$.decision", {"threshold", "release", "min_progress"});
  DecisionRule rule;
  rule.threshold = number(field(jd, "$.decision", "threshold"), "$.decision.threshold");
  rule.release = number(field(jd, "$.decision", "release"), "$.decision.release");
  rule.min_progress = number(field(jd, "$.decision", "min_progress"), "$.decision.min_progress");
  why = rule.validate();
  if (!why.empty()) fail("$.decision", why);

  const std::string an = text(field(j, root, "probability_approx"), "$.probability_approx");
  ProbabilityApprox approx = ProbabilityApprox::mackay;
  if (an == "probit") approx = ProbabilityApprox::probit;
  else if (an != "mackay") fail("$.probability_approx", "must be \"mackay\" or \"probit\", got \"" + an + "\"");

  const json& jtr = field(j, root, "training");
  no_other_fields(jtr, "$.training", {"features", "task"});
  const json& jx = field(jtr, "$.training", "features");
  if (!jx.is_array() || jx.size() < 2) fail("$.training.features", "must be an array of at least 2 rows");
  const Eigen::Index N = static_cast<Eigen::Index>(jx.size());
  const int Fc = w.dim();
  Eigen::MatrixXd X(N, Fc);
  for (Eigen::Index i = 0; i < N; ++i)
    X.row(i) = vector_of(jx[static_cast<size_t>(i)], "$.training.features[" + std::to_string(i) + "]", Fc).transpose();
  const json& jtt = field(jtr, "$.training", "task");
  if (!jtt.is_array() || static_cast<Eigen::Index>(jtt.size()) != N)
    fail("$.training.task", "must be an array of " + std::to_string(N) + " task indices");
  Eigen::VectorXi train_task(N);
  for (Eigen::Index i = 0; i < N; ++i) {
    const std::string p = "$.training.task[" + std::to_string(i) + "]";
    train_task(i) = integer(jtt[static_cast<size_t>(i)], p);
    if (train_task(i) < 0 || train_task(i) >= C) fail(p, "must be in 0.." + std::to_string(C - 1));
  }

  const json& jc = field(j, root, "classifiers");
  if (!jc.is_array() || static_cast<int>(jc.size()) != C)
    fail("$.classifiers", "must be an array of one classifier per task (" + std::to_string(C) + ")");
  std::vector<LaplaceGpc> classifiers;
  for (int c = 0; c < C; ++c) {
    const std::string p = "$.classifiers[" + std::to_string(c) + "]";
    const json& g = jc[static_cast<size_t>(c)];
    no_other_fields(g, p, {"task", "log_ell", "log_sf", "mode", "chol_b", "log_evidence"});
    if (text(field(g, p, "task"), p + ".task") != names[static_cast<size_t>(c)])
      fail(p + ".task", "must be \"" + names[static_cast<size_t>(c)] + "\" (the task order)");
    GpcHyper h;
    h.log_ell = vector_of(field(g, p, "log_ell"), p + ".log_ell", Fc);
    h.log_sf = number(field(g, p, "log_sf"), p + ".log_sf");
    const Eigen::VectorXd phi = vector_of(field(g, p, "mode"), p + ".mode", N);
    const json& jl = field(g, p, "chol_b");
    if (!jl.is_array() || static_cast<Eigen::Index>(jl.size()) != N)
      fail(p + ".chol_b", "must have " + std::to_string(N) + " rows");
    Eigen::MatrixXd L = Eigen::MatrixXd::Zero(N, N);
    for (Eigen::Index i = 0; i < N; ++i)
      L.row(i).head(i + 1) =
          vector_of(jl[static_cast<size_t>(i)], p + ".chol_b[" + std::to_string(i) + "]", i + 1).transpose();
    number(field(g, p, "log_evidence"), p + ".log_evidence");
    Eigen::VectorXd labels(N);
    for (Eigen::Index i = 0; i < N; ++i) labels(i) = train_task(i) == c ? 1.0 : -1.0;
    try {
      classifiers.emplace_back(X, labels, h);
    } catch (const Error& e) {
      fail(p, e.what());
    }
    // The stored posterior must be the one its data and hyper-parameters give.
    const LaplaceMode& m = classifiers.back().mode();
    const double dphi = (m.phi - phi).cwiseAbs().maxCoeff();
    if (!(dphi <= 1e-6 * (1.0 + m.phi.cwiseAbs().maxCoeff())))
      fail(p + ".mode", "disagrees with the mode recomputed from the training data and "
                        "hyper-parameters (max difference " + std::to_string(dphi) + ")");
    const double dl = (m.chol_b - L).cwiseAbs().maxCoeff();
    if (!(dl <= 1e-6 * (1.0 + m.chol_b.cwiseAbs().maxCoeff())))
      fail(p + ".chol_b", "disagrees with the factor recomputed from the training data and "
                          "hyper-parameters (max difference " + std::to_string(dl) + ")");
  }
  no_other_fields(j, root, {"format", "version", "tasks", "features", "decision", "probability_approx",
                            "training", "classifiers"});
  try {
    return TaskRecognizer(std::move(names), w, std::move(classifiers), std::move(train_task), rule, approx);
  } catch (const Error& e) {
    fail(root, e.what());
  }
}

}  // namespace tandem::recognise
