// The model file's strict JSON reader (docs/model.md, "Bundle schema"): every field checked
// against the model's dimensions, and the stored Cholesky factors, inverse Gram matrices and
// weights compared with the ones rebuilt from the stored training data.
#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <sstream>

#include "tandem/core/base64.hpp"
#include "tandem/core/error.hpp"
#include "tandem/core/json_reader.hpp"
#include "tandem/gp/gp_model.hpp"
#include "tandem/model/bundle_json.hpp"

namespace tandem::model {
using nlohmann::json;

namespace {

double get_f64(const unsigned char* p) {
  std::uint64_t u = 0;
  for (int k = 0; k < 8; ++k) u |= std::uint64_t(p[k]) << (8 * k);
  double v;
  std::memcpy(&v, &u, 8);
  return v;
}

// ---- the strict reader (core/json_reader.hpp: "model file: <field>: <reason>") --------------------

std::vector<unsigned char> blob(const JsonReader& r, size_t values) {
  std::vector<unsigned char> bytes;
  if (!from_base64(r.string(), bytes)) r.fail("not valid base64");
  if (bytes.size() != values * 8)
    r.fail("holds " + std::to_string(bytes.size() / 8) + " doubles, expected " + std::to_string(values));
  return bytes;
}

Eigen::MatrixXd matrix(const JsonReader& r, Eigen::Index rows, Eigen::Index cols) {
  r.only({"rows", "cols", "f64le_base64"});
  const auto nr = static_cast<Eigen::Index>(r.integer("rows", 0, 1 << 24));
  const auto nc = static_cast<Eigen::Index>(r.integer("cols", 0, 1 << 24));
  if (nr != rows || nc != cols)
    r.fail("is " + std::to_string(nr) + "×" + std::to_string(nc) + ", expected " + std::to_string(rows) + "×" +
           std::to_string(cols));
  const auto bytes = blob(r["f64le_base64"], static_cast<size_t>(nr) * static_cast<size_t>(nc));
  Eigen::MatrixXd A(nr, nc);
  size_t k = 0;
  for (Eigen::Index i = 0; i < nr; ++i)
    for (Eigen::Index jj = 0; jj < nc; ++jj, k += 8) A(i, jj) = get_f64(&bytes[k]);
  if (!A.allFinite()) r.fail("contains NaN or Inf");
  return A;
}

Eigen::MatrixXd packed(const JsonReader& r, Eigen::Index n) {
  r.only({"order", "lower_f64le_base64"});
  const auto o = static_cast<Eigen::Index>(r.integer("order", 0, 1 << 24));
  if (o != n) r.fail("order " + std::to_string(o) + ", expected " + std::to_string(n));
  const size_t count = static_cast<size_t>(n) * static_cast<size_t>(n + 1) / 2;
  const auto bytes = blob(r["lower_f64le_base64"], count);
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(n, n);
  size_t k = 0;
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index jj = 0; jj <= i; ++jj, k += 8) L(i, jj) = get_f64(&bytes[k]);
  if (!L.allFinite()) r.fail("contains NaN or Inf");
  return L;
}

// Stored and rebuilt factors must agree (rounding allowed across machines).
void same(const Eigen::MatrixXd& stored, const Eigen::MatrixXd& rebuilt, const JsonReader& r,
          const std::string& what) {
  const double scale = std::max(1.0, rebuilt.cwiseAbs().maxCoeff());
  const double diff = (stored - rebuilt).cwiseAbs().maxCoeff();
  if (!(diff <= 1e-8 * scale)) {
    std::ostringstream m;
    m << "the stored " << what << " does not match the one rebuilt from the stored training data "
      << "and hyper-parameters (largest difference " << diff << "): the file is corrupt";
    r.fail(m.str());
  }
}

std::shared_ptr<const gp::GpModel> read_gp(const JsonReader& r, const std::vector<std::string>& inputs,
                                            const std::vector<std::string>& outputs, GpTrainingRecord& rec) {
  r.only({"inputs", "outputs", "n", "d", "e", "X", "Y", "mean", "log_ell", "log_sf", "log_sn", "jitter", "chol",
          "inv_gram", "beta", "training"},
         {"posterior", "n_data", "X_data"});
  const int D = static_cast<int>(inputs.size()), E = static_cast<int>(outputs.size());
  const auto n = static_cast<int>(r.integer("n", 1, 100000));
  const auto d = static_cast<int>(r.integer("d", 1, 100000));
  const auto e = static_cast<int>(r.integer("e", 1, 100000));
  if (d != D) r["d"].fail(std::to_string(d) + " inputs, but the model's state has " + std::to_string(D));
  if (e != E) r["e"].fail(std::to_string(e) + " outputs, expected " + std::to_string(E));
  if (r.names("inputs", D) != inputs) r["inputs"].fail("names do not match the model's state names");
  if (r.names("outputs", E) != outputs) r["outputs"].fail("names do not match the expected outputs");
  // Optional FITC posterior (gp_model.hpp): X holds the n inducing inputs, X_data and Y the data.
  const bool fitc = r.has("posterior");
  if (fitc && r.string("posterior") != "fitc")
    r["posterior"].fail("unknown posterior '" + r.string("posterior") + "' (expected \"fitc\", or no field: exact)");
  if (!fitc && (r.has("n_data") || r.has("X_data"))) r.fail("n_data and X_data belong to a \"posterior\": \"fitc\" GP");
  const int n_data = fitc ? static_cast<int>(r.integer("n_data", n, 10000000)) : n;
  Eigen::MatrixXd X = matrix(r["X"], n, D);
  Eigen::MatrixXd Y = matrix(r["Y"], n_data, E);
  Eigen::MatrixXd X_data = fitc ? matrix(r["X_data"], n_data, D) : Eigen::MatrixXd();
  Eigen::VectorXd mean = r.numbers("mean", E);
  gp::GpHyper h{Eigen::MatrixXd(E, D), r.numbers("log_sf", E), r.numbers("log_sn", E)};
  const JsonReader le = r.array("log_ell", E);
  for (int a = 0; a < E; ++a) h.log_ell.row(a) = le.at(static_cast<size_t>(a)).numbers(D).transpose();
  auto bad_range = [](const Eigen::VectorXd& v) { return (v.array().abs() >= 300).any(); };
  if (bad_range(h.log_sf) || bad_range(h.log_sn) || (h.log_ell.array().abs() >= 300).any())
    r.fail("log hyper-parameters out of range (|log| must be < 300)");
  const Eigen::VectorXd jitter = r.numbers("jitter", E);
  if ((jitter.array() < 0).any()) r["jitter"].fail("negative jitter");
  const JsonReader jc = r.array("chol", E), ji = r.array("inv_gram", E);
  std::vector<Eigen::MatrixXd> L(static_cast<size_t>(E)), Ki(static_cast<size_t>(E));
  for (size_t a = 0; a < static_cast<size_t>(E); ++a) {
    L[a] = packed(jc.at(a), n);
    if (!(L[a].diagonal().array() > 0).all())
      jc.at(a).fail("not a Cholesky factor of a positive definite matrix (a diagonal entry is <= 0)");
    Ki[a] = packed(ji.at(a), n);
  }
  const Eigen::MatrixXd beta = matrix(r["beta"], n, E);
  const JsonReader t = r["training"];
  t.only({"pool", "selection", "covering_radius", "nlml"});
  rec.pool = static_cast<int>(t.integer("pool", 0, 1 << 30));
  rec.selection = t.string("selection");
  rec.covering_radius = t.number("covering_radius");
  const Eigen::VectorXd nl = t.numbers("nlml", E);
  rec.nlml.assign(nl.data(), nl.data() + nl.size());

  std::shared_ptr<const gp::GpModel> g;
  try {
    g = fitc ? std::make_shared<const gp::GpModel>(gp::GpModel::fitc(std::move(X), std::move(X_data), std::move(Y),
                                                                     std::move(h), std::move(mean)))
             : std::make_shared<const gp::GpModel>(std::move(X), std::move(Y), std::move(h), std::move(mean));
  } catch (const Error& err) {
    r.fail(err.what());
  }
  for (int a = 0; a < E; ++a) {
    const auto sa = static_cast<size_t>(a);
    if (std::abs(g->jitter(a) - jitter(a)) > 1e-8 * std::max(1.0, jitter(a)))
      r["jitter"].at(sa).fail("does not match the jitter the stored data need: the file is corrupt");
    Eigen::MatrixXd Lr = g->chol(a);
    Lr.triangularView<Eigen::StrictlyUpper>().setZero();
    same(L[sa], Lr, jc.at(sa), "Cholesky factor");
    Eigen::MatrixXd Kr = g->inv_gram(a);
    Kr.triangularView<Eigen::StrictlyUpper>().setZero();
    same(Ki[sa], Kr, ji.at(sa), "inverse Gram matrix");
  }
  same(beta, g->beta(), r["beta"], "weight matrix beta");
  return g;
}

std::vector<learn::GpmpHyper> read_gpmp(const JsonReader& r, const std::vector<std::string>& dofs) {
  r.expect_array(static_cast<long long>(dofs.size()));
  std::vector<learn::GpmpHyper> out;
  for (size_t i = 0; i < dofs.size(); ++i) {
    const JsonReader e = r.at(i);
    e.only({"dof", "log_ell", "log_sf", "log_sn_pos", "log_sn_vel"});
    if (e.string("dof") != dofs[i]) e["dof"].fail("does not name '" + dofs[i] + "'");
    learn::GpmpHyper h;
    h.log_ell = e.number("log_ell");
    h.log_sf = e.number("log_sf");
    h.log_sn_pos = e.number("log_sn_pos");
    h.log_sn_vel = e.number("log_sn_vel");
    out.push_back(h);
  }
  return out;
}

void check_cov(const Eigen::MatrixXd& P, const JsonReader& r) {
  if ((P - P.transpose()).cwiseAbs().maxCoeff() > 1e-12 * std::max(1.0, P.cwiseAbs().maxCoeff()))
    r.fail("not symmetric");
  Eigen::LLT<Eigen::MatrixXd> llt(P);
  if (llt.info() != Eigen::Success) r.fail("not positive definite");
}

// The state layout: the "state_layout" object or, in files written before it (schema 2 too),
// the separate keys "state", "phase_in_state", "phase_rate_in_state" and "style_dims" with the
// joint count of dims.joints; one form or the other, not both.
StateLayout read_layout(const JsonReader& r, int joints) {
  static constexpr const char* kOld[] = {"state", "phase_in_state", "phase_rate_in_state", "style_dims"};
  StateLayout L;
  if (r.has("state_layout")) {
    for (const char* k : kOld)
      if (r.has(k)) r[k].fail("not with \"state_layout\" (it replaces the separate state keys)");
    const JsonReader o = r["state_layout"];
    o.only({"joints", "velocities", "phase", "rate", "style"});
    L.joints = static_cast<int>(o.integer("joints", 1, 10000));
    if (L.joints != joints)
      o["joints"].fail(std::to_string(L.joints) + ", but dims.joints is " + std::to_string(joints));
    L.velocities = o.boolean("velocities");
    L.phase = o.boolean("phase");
    L.rate = o.boolean("rate");
    L.style = static_cast<int>(o.integer("style", 0, StateLayout::kMaxStyle));
    if (const std::string e = L.validate(); !e.empty()) o.fail(e);
    return L;
  }
  bool any = false;
  for (const char* k : kOld) any = any || r.has(k);
  if (!any) r.fail_field("state_layout", "missing");
  for (const char* k : kOld)
    if (!r.has(k)) r.fail_field(k, "missing (or \"state_layout\" instead)");
  L.joints = joints;
  L.velocities = r.choice("state", {"positions", "positions+velocities"}) == 1;
  L.phase = r.boolean("phase_in_state");
  L.rate = r.boolean("phase_rate_in_state");
  if (L.rate && !L.phase) r["phase_rate_in_state"].fail("a phase rate needs the phase in the state");
  L.style = static_cast<int>(r.integer("style_dims", 0, StateLayout::kMaxStyle));
  if (L.style > 0 && !L.rate) r["style_dims"].fail("a style state needs the phase and its rate in the state");
  return L;
}

}  // namespace

Bundle bundle_from_json(const JsonReader& r) {
  const json& j = r.json();
  if (!j.is_object()) r.fail(std::string("expected an object, got ") + j.type_name());
  if (!j.contains("format") || !j["format"].is_string() || j["format"].get<std::string>() != "tandem-model")
    (r.has("format") ? r["format"] : r).fail("not a tandem model file (expected \"format\": \"tandem-model\")");
  const auto version = r.integer("schema_version", -1000000, 1000000);
  if (version != kBundleSchemaVersion)
    r["schema_version"].fail("version " + std::to_string(version) + " is not supported (this tandem reads version " +
                             std::to_string(kBundleSchemaVersion) + ")");
  r.only({"format", "schema_version", "dims", "state_names", "human", "robot", "period_s", "tasks", "training",
          "provenance", "recognizer"},
         {"state_layout", "state", "phase_in_state", "phase_rate_in_state", "style_dims"});  // read_layout
  Bundle b;
  const JsonReader dims = r["dims"];
  dims.only({"state", "observation", "joints"});
  const auto D = static_cast<int>(dims.integer("state", 1, 10000));
  const auto F = static_cast<int>(dims.integer("observation", 1, 10000));
  const auto J = static_cast<int>(dims.integer("joints", 1, 10000));
  b.layout = read_layout(r, J);
  if (D != b.layout.dim())
    dims["state"].fail(std::to_string(D) + " does not fit " + std::to_string(J) + " joints with a " +
                       b.layout.describe() + " state");
  const JsonReader hu = r["human"];
  hu.only({"dofs", "unit"});
  b.human_dofs = hu.names("dofs", F);
  b.human_unit = hu.string("unit");
  const JsonReader ro = r["robot"];
  ro.only({"joints", "unit", "velocity_unit"});
  b.robot_dofs = ro.names("joints", J);
  b.robot_unit = ro.string("unit");
  ro.string("velocity_unit");
  const auto sn = b.layout.names(b.robot_dofs);
  if (r.names("state_names", D) != sn) r["state_names"].fail("do not match the robot joints and the state kind");
  b.period = r.number("period_s");
  if (!(b.period > 0)) r["period_s"].fail("must be > 0");

  const JsonReader tasks = r.array("tasks");
  if (tasks.size() == 0) tasks.fail("expected a non-empty array");
  for (size_t i = 0; i < tasks.size(); ++i) {
    const JsonReader tj = tasks.at(i);
    tj.only({"label", "demonstrations", "mean_duration_s", "estimated_step_us", "targets", "style_variance_kept",
             "initial_mean", "initial_cov", "f", "h", "gpmp"},
            {"noise_inflation", "progressive_update", "f_advanced_inputs", "rate_walk", "nis_scale", "novelty_noise", "step_cost",
             "rate_modes", "observation_step_limit"});
    TaskModel t;
    t.label = tj.string("label");
    if (t.label.empty()) tj["label"].fail("empty");
    for (const auto& o : b.tasks)
      if (o.label == t.label) tj["label"].fail("'" + t.label + "' appears twice");
    t.demonstrations = static_cast<int>(tj.integer("demonstrations", 1, 1 << 30));
    t.mean_duration = tj.number("mean_duration_s");
    t.estimated_step_us = tj.number("estimated_step_us");
    const JsonReader tg = tj.array("targets", D);
    std::vector<filter::Targets> targets;
    for (size_t k = 0; k < tg.size(); ++k) {
      const size_t v = tg.at(k).choice({"delta", "absolute", "advance"});
      if (v == 2 && (static_cast<int>(k) != b.layout.phase_index() || b.layout.rate_index() < 0))
        tg.at(k).fail("\"advance\" needs the phase rate as the next state component");
      targets.push_back(v == 0 ? filter::Targets::delta : v == 2 ? filter::Targets::advance : filter::Targets::absolute);
    }
    if (tj.has("noise_inflation")) {
      t.noise_inflation = tj.number("noise_inflation");
      if (!(t.noise_inflation >= 1.0)) tj["noise_inflation"].fail("must be >= 1");
    }
    if (tj.has("nis_scale")) {
      t.nis_scale = tj.number("nis_scale");
      if (!(t.nis_scale >= 1e-3 && t.nis_scale <= 1.0)) tj["nis_scale"].fail("must be in [0.001, 1]");
    }
    if (tj.has("novelty_noise")) {
      const JsonReader nn = tj["novelty_noise"];
      nn.only({"variance", "autocorrelation"});
      t.novelty_variance = nn.number("variance");
      t.novelty_autocorrelation = nn.number("autocorrelation");
      if (!(t.novelty_variance > 0.0 && t.novelty_variance <= 1e6)) nn["variance"].fail("must be in (0, 1e6]");
      if (!(t.novelty_autocorrelation >= 0.0 && t.novelty_autocorrelation <= 0.999))
        nn["autocorrelation"].fail("must be in [0, 0.999]");
    }
    if (tj.has("step_cost")) {  // informative: the step cost model measured at training
      const JsonReader sc = tj["step_cost"];
      sc.only({"ns_per_flop", "ns_per_exp", "overhead_us", "samples"});
      t.cost_measured = true;
      t.step_cost.ns_per_flop = sc.number("ns_per_flop");
      t.step_cost.ns_per_exp = sc.number("ns_per_exp");
      t.step_cost.overhead_us = sc.number("overhead_us");
      if (!(t.step_cost.ns_per_flop > 0 && t.step_cost.ns_per_exp > 0 && t.step_cost.overhead_us >= 0))
        sc.fail("ns_per_flop and ns_per_exp must be > 0, overhead_us >= 0");
      const JsonReader ss = sc.array("samples");
      for (size_t i = 0; i < ss.size(); ++i) {
        const Eigen::VectorXd v = ss.at(i).numbers(4);
        auto points = [](double n) { return n >= 1 && n <= 1e6 && n == std::floor(n); };
        if (!(points(v(0)) && points(v(1)) && v(2) >= 0 && v(3) >= 0))
          ss.at(i).fail("must be [N_f >= 1, N_h >= 1, measured us >= 0, counted us >= 0]");
        t.cost_samples.push_back({static_cast<int>(v(0)), static_cast<int>(v(1)), v(2), v(3)});
      }
    }
    if (tj.has("rate_walk")) {
      if (b.layout.rate_index() < 0) tj["rate_walk"].fail("needs the phase rate in the state");
      t.rate_walk = tj.number("rate_walk");
      if (!(t.rate_walk >= 0.0 && t.rate_walk <= 10.0)) tj["rate_walk"].fail("must be in [0, 10]");
    }
    t.style_variance_kept = tj.number("style_variance_kept");
    if (!(t.style_variance_kept >= 0 && t.style_variance_kept <= 1 + 1e-12))
      tj["style_variance_kept"].fail("must be in [0, 1]");
    t.initial_mean = tj.numbers("initial_mean", D);
    t.initial_cov = matrix(tj["initial_cov"], D, D);
    check_cov(t.initial_cov, tj["initial_cov"]);
    auto f = read_gp(tj["f"], sn, f_output_names(sn, targets), t.f_record);
    auto h = read_gp(tj["h"], sn, b.human_dofs, t.h_record);
    {
      bool advanced = false;  // optional (old files: f reads ξ_{k−1})
      if (tj.has("f_advanced_inputs")) {
        advanced = tj.boolean("f_advanced_inputs");
        if (advanced && std::find(targets.begin(), targets.end(), filter::Targets::advance) == targets.end())
          tj["f_advanced_inputs"].fail("needs an \"advance\" target (a phase and its rate)");
      }
      auto fm = std::make_shared<filter::GpAdfModel>(f, h, std::move(targets), advanced);
      if (tj.has("progressive_update")) {  // optional (old files: the plain update)
        const JsonReader pu = tj["progressive_update"];
        pu.only({"max_steps", "ratio"});
        filter::ProgressiveUpdate p;
        p.max_steps = static_cast<int>(pu.integer("max_steps", 1, 64));
        p.ratio = pu.number("ratio");
        if (!(p.ratio > 0.0)) pu["ratio"].fail("must be > 0");
        fm->set_progressive(p);
      }
      if (tj.has("rate_modes")) {  // optional (old files: one filter)
        const JsonReader rj = tj["rate_modes"];
        rj.only({"walks", "extra_var", "transition", "initial"});
        if (b.layout.rate_index() < 0) rj.fail("needs the phase rate in the state");
        const Eigen::Index M = static_cast<Eigen::Index>(rj.array("extra_var").size());
        if (M < 2 || M > filter::RateModes::kMaxModes)
          rj["extra_var"].fail("expected 2 to " + std::to_string(filter::RateModes::kMaxModes) + " modes");
        filter::RateModes rm;
        rm.count = static_cast<int>(M);
        rm.rate_index = b.layout.rate_index();
        const Eigen::VectorXd extra = rj.numbers("extra_var", M), walks = rj.numbers("walks", M),
                              initial = rj.numbers("initial", M);
        const JsonReader tr = rj.array("transition", M);
        for (Eigen::Index j = 0; j < M; ++j) {
          const size_t u = static_cast<size_t>(j);
          rm.extra_var[u] = extra(j);
          rm.walk[u] = walks(j);
          rm.initial[u] = initial(j);
          const Eigen::VectorXd row = tr.at(u).numbers(M);
          for (Eigen::Index i = 0; i < M; ++i) rm.transition[u][static_cast<size_t>(i)] = row(i);
        }
        if (const std::string e = rm.validate(b.layout.dim()); !e.empty()) rj.fail(e);
        fm->set_rate_modes(rm);
      }
      if (tj.has("observation_step_limit")) {  // optional (old files: no jump test)
        const Eigen::VectorXd L = tj.numbers("observation_step_limit", fm->obs_dim());
        if (!(L.array() > 0.0).all()) tj["observation_step_limit"].fail("must be > 0");
        fm->set_observation_step_limit(L);
      }
      t.filter = std::move(fm);
    }
    const JsonReader gm = tj["gpmp"];
    gm.only({"human", "robot"});
    t.human_gpmp = read_gpmp(gm["human"], b.human_dofs);
    t.robot_gpmp = read_gpmp(gm["robot"], b.robot_dofs);
    b.tasks.push_back(std::move(t));
  }
  const JsonReader tr = r["training"];
  tr.only({"budget_us", "max_points", "stride", "ns_per_flop", "ns_per_exp", "overhead_us", "gpmp_grid",
           "gpmp_restarts", "gp_restarts"},
          {"shared_length_scales", "sparse"});
  if (tr.has("shared_length_scales")) b.training.shared_length_scales = tr.boolean("shared_length_scales");
  if (tr.has("sparse")) b.training.sparse = tr.boolean("sparse");
  b.training.budget_us = tr.number("budget_us");
  b.training.max_points = static_cast<int>(tr.integer("max_points", 0, 1 << 30));
  b.training.stride = static_cast<int>(tr.integer("stride", 1, 1 << 20));
  b.training.ns_per_flop = tr.number("ns_per_flop");
  b.training.ns_per_exp = tr.number("ns_per_exp");
  b.training.overhead_us = tr.number("overhead_us");
  b.training.gpmp_grid = static_cast<int>(tr.integer("gpmp_grid", 0, 1 << 20));
  b.training.gpmp_restarts = static_cast<int>(tr.integer("gpmp_restarts", 0, 1000));
  b.training.gp_restarts = static_cast<int>(tr.integer("gp_restarts", 0, 1000));
  const JsonReader pv = r["provenance"];
  pv.only({"tool", "command", "created_utc", "inputs"});
  b.provenance.tool = pv.string("tool");
  b.provenance.command = pv.string("command");
  b.provenance.created_utc = pv.string("created_utc");
  const JsonReader inputs = pv.array("inputs");
  for (size_t i = 0; i < inputs.size(); ++i) {
    const JsonReader f = inputs.at(i);
    f.only({"path", "bytes", "fnv1a64"});
    InputFile in;
    in.path = f.string("path");
    in.bytes = f["bytes"].count();
    in.fnv1a64 = f.string("fnv1a64");
    b.provenance.inputs.push_back(in);
  }
  const JsonReader rec = r["recognizer"];
  if (!rec.is_null() && !rec.json().is_object())
    rec.fail(std::string("expected null or an object, got ") + rec.json().type_name());
  // Parsed and checked against the bundle by the recognise stage (recognise/model_file.hpp).
  try {
    b.check();
  } catch (const Error& e) {
    r.fail(e.what());
  }
  return b;
}

Bundle bundle_from_json(const json& j) { return bundle_from_json(JsonReader(j, "model file")); }

}  // namespace tandem::model
