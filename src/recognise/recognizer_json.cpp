#include "tandem/recognise/recognizer_json.hpp"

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

json window_json(const FeatureWindow& w) {
  return json{{"channels", w.channels},
              {"points", w.points},
              {"path_length", w.path_length},
              {"relative_to_start", w.relative_to_start},
              {"min_step", w.min_step},
              {"unit", unit_name(w.unit)},
              {"length", w.length},
              {"path_quantile", w.path_quantile},
              {"nominal_seconds", w.nominal_seconds},
              {"typical_duration", w.typical_duration}};
}

FeatureWindow read_window(const JsonReader& jf) {
  jf.only({"channels", "points", "path_length", "relative_to_start", "min_step", "unit", "length", "path_quantile",
           "nominal_seconds", "typical_duration"});
  constexpr long long kInt = 1000000000LL;
  FeatureWindow w;
  w.channels = static_cast<int>(jf.integer("channels", -kInt, kInt));
  w.points = static_cast<int>(jf.integer("points", -kInt, kInt));
  w.path_length = jf.number("path_length");
  w.relative_to_start = jf.boolean("relative_to_start");
  w.min_step = jf.number("min_step");
  w.unit = jf.choice("unit", {"seconds", "fraction"}) == 0 ? WindowUnit::seconds : WindowUnit::fraction;
  w.length = jf.number("length");
  w.path_quantile = jf.number("path_quantile");
  w.nominal_seconds = jf.number("nominal_seconds");
  w.typical_duration = jf.number("typical_duration");
  if (const std::string why = w.validate(); !why.empty()) jf.fail(why);
  return w;
}

// One classifier set: its training rows and tasks, and per task the hyper-parameters and the
// Laplace posterior (which the reader recomputes and checks).
json training_json(const Eigen::MatrixXd& X, const Eigen::VectorXi& task) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < X.rows(); ++i) rows.push_back(vec(X.row(i).transpose()));
  json tasks = json::array();
  for (Eigen::Index i = 0; i < task.size(); ++i) tasks.push_back(task(i));
  return json{{"features", rows}, {"task", tasks}};
}

json classifiers_json(const std::vector<std::string>& names, const std::vector<LaplaceGpc>& set) {
  json classifiers = json::array();
  for (size_t c = 0; c < set.size(); ++c) {
    const LaplaceGpc& g = set[c];
    json chol = json::array();
    for (int i = 0; i < g.n(); ++i) chol.push_back(vec(g.mode().chol_b.row(i).head(i + 1).transpose()));
    classifiers.push_back({{"task", names[c]},
                           {"log_ell", vec(g.hyper().log_ell)},
                           {"log_sf", g.hyper().log_sf},
                           {"mode", vec(g.mode().phi)},
                           {"chol_b", chol},
                           {"log_evidence", g.mode().log_evidence}});
  }
  return classifiers;
}

// The training rows and tasks of a set (at least 2 rows of Fc features, tasks in 0..C−1).
void read_training(const JsonReader& jtr, int Fc, int C, Eigen::MatrixXd& X, Eigen::VectorXi& train_task) {
  jtr.only({"features", "task"});
  const JsonReader jx = jtr.array("features");
  if (jx.size() < 2) jx.fail("must be an array of at least 2 rows");
  const Eigen::Index N = static_cast<Eigen::Index>(jx.size());
  X.resize(N, Fc);
  for (Eigen::Index i = 0; i < N; ++i) X.row(i) = jx.at(static_cast<size_t>(i)).numbers(Fc).transpose();
  const JsonReader jtt = jtr.array("task", N);
  train_task.resize(N);
  for (Eigen::Index i = 0; i < N; ++i)
    train_task(i) = static_cast<int>(jtt.at(static_cast<size_t>(i)).integer(0, C - 1));
}

// A set's classifiers, each rebuilt from the training rows and its hyper-parameters; the stored
// posterior must be the one they give.
std::vector<LaplaceGpc> read_classifiers(const JsonReader& jc, const std::vector<std::string>& names,
                                         const Eigen::MatrixXd& X, const Eigen::VectorXi& train_task) {
  const Eigen::Index N = X.rows();
  const auto Fc = static_cast<int>(X.cols());
  std::vector<LaplaceGpc> classifiers;
  for (size_t c = 0; c < names.size(); ++c) {
    const JsonReader g = jc.at(c);
    g.only({"task", "log_ell", "log_sf", "mode", "chol_b", "log_evidence"});
    if (g.string("task") != names[c]) g["task"].fail("must be \"" + names[c] + "\" (the task order)");
    GpcHyper h;
    h.log_ell = g.numbers("log_ell", Fc);
    h.log_sf = g.number("log_sf");
    const Eigen::VectorXd phi = g.numbers("mode", N);
    const JsonReader jl = g.array("chol_b", N);
    Eigen::MatrixXd L = Eigen::MatrixXd::Zero(N, N);
    for (Eigen::Index i = 0; i < N; ++i) L.row(i).head(i + 1) = jl.at(static_cast<size_t>(i)).numbers(i + 1).transpose();
    g.number("log_evidence");
    Eigen::VectorXd labels(N);
    for (Eigen::Index i = 0; i < N; ++i) labels(i) = train_task(i) == static_cast<int>(c) ? 1.0 : -1.0;
    try {
      classifiers.emplace_back(X, labels, h);
    } catch (const Error& e) {
      g.fail(e.what());
    }
    const LaplaceMode& m = classifiers.back().mode();
    const double dphi = (m.phi - phi).cwiseAbs().maxCoeff();
    if (!(dphi <= 1e-6 * (1.0 + m.phi.cwiseAbs().maxCoeff())))
      g["mode"].fail("disagrees with the mode recomputed from the training data and hyper-parameters (max difference " +
                     std::to_string(dphi) + ")");
    const double dl = (m.chol_b - L).cwiseAbs().maxCoeff();
    if (!(dl <= 1e-6 * (1.0 + m.chol_b.cwiseAbs().maxCoeff())))
      g["chol_b"].fail("disagrees with the factor recomputed from the training data and hyper-parameters (max "
                       "difference " + std::to_string(dl) + ")");
  }
  return classifiers;
}

}  // namespace

void to_json(nlohmann::json& j, const TaskRecognizer& m) {
  j = json{{"format", kRecognizerFormat},
           {"version", kRecognizerVersion},
           {"tasks", m.task_names()},
           {"features", window_json(m.window())},
           {"decision",
            {{"threshold", m.rule().threshold},
             {"release", m.rule().release},
             {"min_progress", m.rule().min_progress}}},
           {"probability_approx", approx_name(m.approx())},
           {"training", training_json(m.training_features(), m.training_tasks())},
           {"classifiers", classifiers_json(m.task_names(), m.classifiers())}};
  if (!m.selection().empty()) j["selection"] = m.selection();
  if (!m.partial_classifiers().empty())  // optional: RecognizerOptions::partial_classifiers
    j["partial"] = {{"training", training_json(m.partial_classifiers().front().inputs(), m.partial_training_tasks())},
                    {"classifiers", classifiers_json(m.task_names(), m.partial_classifiers())}};
  if (m.has_later())  // optional: RecognizerOptions::later_offset
    j["later"] = {{"offset", m.later().offset},
                  {"features", window_json(m.later().window)},
                  {"training", training_json(m.later().classifiers.front().inputs(), m.later().train_task)},
                  {"classifiers", classifiers_json(m.task_names(), m.later().classifiers)}};
}

TaskRecognizer recognizer_from_json(const nlohmann::json& j) { return recognizer_from_json(JsonReader(j, "recognizer")); }

TaskRecognizer recognizer_from_json(const JsonReader& r) {
  if (!r.json().is_object()) r.fail(std::string("expected an object, got ") + r.json().type_name());
  if (r.string("format") != kRecognizerFormat) r["format"].fail(std::string("must be \"") + kRecognizerFormat + "\"");
  const auto version = r.integer("version", -1000000000LL, 1000000000LL);
  if (version != kRecognizerVersion)
    r["version"].fail("unsupported version " + std::to_string(version) + " (this build reads " +
                      std::to_string(kRecognizerVersion) + ")");
  r.only({"format", "version", "tasks", "features", "decision", "probability_approx", "training", "classifiers"},
         {"selection", "partial", "later"});

  const JsonReader jt = r.array("tasks");
  if (jt.size() == 0) jt.fail("the model has no tasks");
  std::vector<std::string> names;
  for (size_t c = 0; c < jt.size(); ++c) names.push_back(jt.at(c).string());
  const int C = static_cast<int>(names.size());

  const FeatureWindow w = read_window(r["features"]);

  const JsonReader jd = r["decision"];
  jd.only({"threshold", "release", "min_progress"});
  DecisionRule rule;
  rule.threshold = jd.number("threshold");
  rule.release = jd.number("release");
  rule.min_progress = jd.number("min_progress");
  if (const std::string why = rule.validate(); !why.empty()) jd.fail(why);

  const ProbabilityApprox approx =
      r.choice("probability_approx", {"mackay", "probit"}) == 0 ? ProbabilityApprox::mackay : ProbabilityApprox::probit;

  const int Fc = w.dim();
  Eigen::MatrixXd X;
  Eigen::VectorXi train_task;
  read_training(r["training"], Fc, C, X, train_task);
  std::vector<LaplaceGpc> classifiers = read_classifiers(r.array("classifiers", C), names, X, train_task);
  std::vector<LaplaceGpc> partial;
  Eigen::VectorXi partial_task;
  if (r.has("partial")) {
    const JsonReader jp = r["partial"];
    jp.only({"training", "classifiers"});
    Eigen::MatrixXd Xp;
    read_training(jp["training"], Fc, C, Xp, partial_task);
    partial = read_classifiers(jp.array("classifiers", C), names, Xp, partial_task);
  }
  LaterWindow later;
  Eigen::MatrixXd X_later;
  if (r.has("later")) {
    const JsonReader jl = r["later"];
    jl.only({"offset", "features", "training", "classifiers"});
    later.offset = jl.number("offset");
    later.window = read_window(jl["features"]);
    read_training(jl["training"], later.window.dim(), C, X_later, later.train_task);
    later.classifiers = read_classifiers(jl.array("classifiers", C), names, X_later, later.train_task);
  }
  const std::string selection = r.has("selection") ? r.string("selection") : std::string();
  try {
    return TaskRecognizer(std::move(names), w, std::move(classifiers), std::move(train_task), rule, approx)
        .with_selection(selection)
        .with_partial_classifiers(std::move(partial), std::move(partial_task))
        .with_later(std::move(later));
  } catch (const Error& e) {
    r.fail(e.what());
  }
}

}  // namespace tandem::recognise
