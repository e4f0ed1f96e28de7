#include "tandem/model/bundle.hpp"

#include <Eigen/Cholesky>
#include <array>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>

#include "tandem/core/error.hpp"
#include "tandem/gp/gp_model.hpp"
#include "tandem/model/bundle_json.hpp"

namespace tandem::model {
using nlohmann::json;

// ---- small helpers ---------------------------------------------------------------------------

// Output names of f: "delta <state>" for an increment, "advance <state>" for an increment beyond
// the rate (filter::Targets::advance), "<state>" for an absolute output.
std::vector<std::string> f_output_names(const std::vector<std::string>& s, const std::vector<filter::Targets>& t) {
  std::vector<std::string> o;
  for (size_t i = 0; i < s.size(); ++i)
    o.push_back(t[i] == filter::Targets::delta ? "delta " + s[i] : t[i] == filter::Targets::advance ? "advance " + s[i] : s[i]);
  return o;
}

namespace {
const char* target_name(filter::Targets t) {
  return t == filter::Targets::delta ? "delta" : t == filter::Targets::advance ? "advance" : "absolute";
}
}  // namespace

const TaskModel& Bundle::task(const std::string& label) const {
  std::string all;
  for (const auto& t : tasks) {
    if (t.label == label) return t;
    all += (all.empty() ? "" : ", ") + t.label;
  }
  throw Error("model has no task '" + label + "' (tasks: " + all + ")");
}

namespace {

constexpr char kB64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

std::string to_base64(const std::vector<unsigned char>& in) {
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = (unsigned(in[i]) << 16) | (unsigned(in[i + 1]) << 8) | in[i + 2];
    out += kB64[(v >> 18) & 63];
    out += kB64[(v >> 12) & 63];
    out += kB64[(v >> 6) & 63];
    out += kB64[v & 63];
  }
  if (i < in.size()) {
    unsigned v = unsigned(in[i]) << 16;
    if (i + 1 < in.size()) v |= unsigned(in[i + 1]) << 8;
    out += kB64[(v >> 18) & 63];
    out += kB64[(v >> 12) & 63];
    out += i + 1 < in.size() ? kB64[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

// false on any character outside the alphabet or a bad length.
bool from_base64(const std::string& s, std::vector<unsigned char>& out) {
  static const auto table = [] {
    std::array<int, 256> t{};
    t.fill(-1);
    for (int i = 0; i < 64; ++i) t[static_cast<unsigned char>(kB64[i])] = i;
    return t;
  }();
  if (s.size() % 4 != 0) return false;
  out.clear();
  out.reserve(s.size() / 4 * 3);
  for (size_t i = 0; i < s.size(); i += 4) {
    int v[4];
    int pad = 0;
    for (int k = 0; k < 4; ++k) {
      const char c = s[i + static_cast<size_t>(k)];
      if (c == '=' && i + 4 == s.size() && k >= 2) {
        v[k] = 0;
        ++pad;
        continue;
      }
      if (pad) return false;
      v[k] = table[static_cast<unsigned char>(c)];
      if (v[k] < 0) return false;
    }
    const unsigned w = (unsigned(v[0]) << 18) | (unsigned(v[1]) << 12) | (unsigned(v[2]) << 6) | unsigned(v[3]);
    out.push_back(static_cast<unsigned char>(w >> 16));
    if (pad < 2) out.push_back(static_cast<unsigned char>(w >> 8));
    if (pad < 1) out.push_back(static_cast<unsigned char>(w));
  }
  return true;
}

void put_f64(std::vector<unsigned char>& bytes, double v) {
  std::uint64_t u;
  std::memcpy(&u, &v, 8);
  for (int k = 0; k < 8; ++k) bytes.push_back(static_cast<unsigned char>(u >> (8 * k)));
}

double get_f64(const unsigned char* p) {
  std::uint64_t u = 0;
  for (int k = 0; k < 8; ++k) u |= std::uint64_t(p[k]) << (8 * k);
  double v;
  std::memcpy(&v, &u, 8);
  return v;
}

json matrix_json(const Eigen::MatrixXd& A) {
  std::vector<unsigned char> bytes;
  bytes.reserve(static_cast<size_t>(A.size()) * 8);
  for (Eigen::Index i = 0; i < A.rows(); ++i)
    for (Eigen::Index j = 0; j < A.cols(); ++j) put_f64(bytes, A(i, j));
  return {{"rows", A.rows()}, {"cols", A.cols()}, {"f64le_base64", to_base64(bytes)}};
}

json packed_json(const Eigen::MatrixXd& L) {  // lower triangle, row by row
  std::vector<unsigned char> bytes;
  for (Eigen::Index i = 0; i < L.rows(); ++i)
    for (Eigen::Index j = 0; j <= i; ++j) put_f64(bytes, L(i, j));
  return {{"order", L.rows()}, {"lower_f64le_base64", to_base64(bytes)}};
}

json vec_json(const Eigen::VectorXd& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

json gp_json(const gp::GpModel& g, const std::vector<std::string>& inputs,
             const std::vector<std::string>& outputs, const GpTrainingRecord& rec) {
  json j;
  j["inputs"] = inputs;
  j["outputs"] = outputs;
  j["n"] = g.n();
  j["d"] = g.d();
  j["e"] = g.e();
  j["X"] = matrix_json(g.inputs());
  j["Y"] = matrix_json(g.targets());
  j["mean"] = vec_json(g.mean());
  j["log_ell"] = json::array();
  for (int a = 0; a < g.e(); ++a) j["log_ell"].push_back(vec_json(g.hyper().log_ell.row(a).transpose()));
  j["log_sf"] = vec_json(g.hyper().log_sf);
  j["log_sn"] = vec_json(g.hyper().log_sn);
  j["jitter"] = json::array();
  j["chol"] = json::array();
  j["inv_gram"] = json::array();
  for (int a = 0; a < g.e(); ++a) {
    j["jitter"].push_back(g.jitter(a));
    j["chol"].push_back(packed_json(g.chol(a)));
    j["inv_gram"].push_back(packed_json(g.inv_gram(a)));
  }
  j["beta"] = matrix_json(g.beta());
  j["training"] = {{"pool", rec.pool},
                   {"selection", rec.selection},
                   {"covering_radius", rec.covering_radius},
                   {"nlml", rec.nlml}};
  return j;
}

json gpmp_json(const std::vector<learn::GpmpHyper>& h, const std::vector<std::string>& dofs) {
  json a = json::array();
  for (size_t i = 0; i < h.size(); ++i)
    a.push_back({{"dof", dofs[i]},
                 {"log_ell", h[i].log_ell},
                 {"log_sf", h[i].log_sf},
                 {"log_sn_pos", h[i].log_sn_pos},
                 {"log_sn_vel", h[i].log_sn_vel}});
  return a;
}

// ---- the strict reader -----------------------------------------------------------------------

[[noreturn]] void fail(const std::string& where, const std::string& why) {
  throw Error("model file: " + where + ": " + why);
}

const char* type_name(const json& j) { return j.type_name(); }

// `optional`: fields of `allowed` that may be missing (they have a default).
void only(const json& o, const std::string& where, std::initializer_list<const char*> allowed,
          std::initializer_list<const char*> optional = {}) {
  if (!o.is_object()) fail(where, std::string("expected an object, got ") + type_name(o));
  for (auto it = o.begin(); it != o.end(); ++it) {
    bool ok = false;
    for (const char* a : allowed) ok = ok || it.key() == a;
    if (!ok) fail(where, "unknown field '" + it.key() + "'");
  }
  for (const char* a : allowed) {
    bool opt = false;
    for (const char* b : optional) opt = opt || std::strcmp(a, b) == 0;
    if (!opt && !o.contains(a)) fail(where, std::string("missing field '") + a + "'");
  }
}

std::string sub(const std::string& where, const std::string& key) {
  return where.empty() ? key : where + "." + key;
}

double number(const json& j, const std::string& where) {
  if (!j.is_number()) fail(where, std::string("expected a number, got ") + type_name(j));
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(where, "not a finite number");
  return v;
}

int integer(const json& j, const std::string& where, int lo, int hi) {
  if (!j.is_number_integer()) fail(where, std::string("expected an integer, got ") + type_name(j));
  const auto v = j.get<long long>();
  if (v < lo || v > hi)
    fail(where, std::to_string(v) + " is out of range [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return static_cast<int>(v);
}

std::string string(const json& j, const std::string& where) {
  if (!j.is_string()) fail(where, std::string("expected a string, got ") + type_name(j));
  return j.get<std::string>();
}

std::vector<std::string> names(const json& j, const std::string& where, size_t n) {
  if (!j.is_array()) fail(where, std::string("expected an array of names, got ") + type_name(j));
  if (j.size() != n) fail(where, std::to_string(j.size()) + " names, expected " + std::to_string(n));
  std::vector<std::string> out;
  std::set<std::string> seen;
  for (size_t i = 0; i < j.size(); ++i) {
    out.push_back(string(j[i], where + "[" + std::to_string(i) + "]"));
    if (out.back().empty()) fail(where, "empty name");
    if (!seen.insert(out.back()).second) fail(where, "name '" + out.back() + "' appears twice");
  }
  return out;
}

Eigen::VectorXd numbers(const json& j, const std::string& where, Eigen::Index n) {
  if (!j.is_array()) fail(where, std::string("expected an array of numbers, got ") + type_name(j));
  if (static_cast<Eigen::Index>(j.size()) != n)
    fail(where, std::to_string(j.size()) + " entries, expected " + std::to_string(n));
  Eigen::VectorXd v(n);
  for (Eigen::Index i = 0; i < n; ++i) v(i) = number(j[static_cast<size_t>(i)], where + "[" + std::to_string(i) + "]");
  return v;
}

std::vector<unsigned char> blob(const json& j, const std::string& where, size_t values) {
  const std::string s = string(j, where);
  std::vector<unsigned char> bytes;
  if (!from_base64(s, bytes)) fail(where, "not valid base64");
  if (bytes.size() != values * 8)
    fail(where, std::to_string(bytes.size() / 8) + " doubles, expected " + std::to_string(values));
  return bytes;
}

Eigen::MatrixXd matrix(const json& j, const std::string& where, Eigen::Index rows, Eigen::Index cols) {
  only(j, where, {"rows", "cols", "f64le_base64"});
  const int r = integer(j["rows"], where + ".rows", 0, 1 << 24);
  const int c = integer(j["cols"], where + ".cols", 0, 1 << 24);
  if (r != rows || c != cols)
    fail(where, "is " + std::to_string(r) + "×" + std::to_string(c) + ", expected " +
                    std::to_string(rows) + "×" + std::to_string(cols));
  const auto bytes = blob(j["f64le_base64"], where + ".f64le_base64", static_cast<size_t>(r) * static_cast<size_t>(c));
  Eigen::MatrixXd A(r, c);
  size_t k = 0;
  for (Eigen::Index i = 0; i < r; ++i)
    for (Eigen::Index jj = 0; jj < c; ++jj, k += 8) A(i, jj) = get_f64(&bytes[k]);
  if (!A.allFinite()) fail(where, "contains NaN or Inf");
  return A;
}

Eigen::MatrixXd packed(const json& j, const std::string& where, Eigen::Index n) {
  only(j, where, {"order", "lower_f64le_base64"});
  const int o = integer(j["order"], where + ".order", 0, 1 << 24);
  if (o != n) fail(where, "order " + std::to_string(o) + ", expected " + std::to_string(n));
  const size_t count = static_cast<size_t>(n) * static_cast<size_t>(n + 1) / 2;
  const auto bytes = blob(j["lower_f64le_base64"], where + ".lower_f64le_base64", count);
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(n, n);
  size_t k = 0;
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index jj = 0; jj <= i; ++jj, k += 8) L(i, jj) = get_f64(&bytes[k]);
  if (!L.allFinite()) fail(where, "contains NaN or Inf");
  return L;
}

// Stored and rebuilt factors must agree (rounding allowed across machines).
void same(const Eigen::MatrixXd& stored, const Eigen::MatrixXd& rebuilt, const std::string& where,
          const std::string& what) {
  const double scale = std::max(1.0, rebuilt.cwiseAbs().maxCoeff());
  const double diff = (stored - rebuilt).cwiseAbs().maxCoeff();
  if (!(diff <= 1e-8 * scale)) {
    std::ostringstream m;
    m << "the stored " << what << " does not match the one rebuilt from the stored training data "
      << "and hyper-parameters (largest difference " << diff << "): the file is corrupt";
    fail(where, m.str());
  }
}

std::shared_ptr<const gp::GpModel> read_gp(const json& j, const std::string& where,
                                            const std::vector<std::string>& inputs,
                                            const std::vector<std::string>& outputs,
                                            GpTrainingRecord& rec) {
  only(j, where, {"inputs", "outputs", "n", "d", "e", "X", "Y", "mean", "log_ell", "log_sf",
                  "log_sn", "jitter", "chol", "inv_gram", "beta", "training"});
  const int D = static_cast<int>(inputs.size()), E = static_cast<int>(outputs.size());
  const int n = integer(j["n"], sub(where, "n"), 1, 100000);
  const int d = integer(j["d"], sub(where, "d"), 1, 100000);
  const int e = integer(j["e"], sub(where, "e"), 1, 100000);
  if (d != D) fail(sub(where, "d"), std::to_string(d) + " inputs, but the model's state has " + std::to_string(D));
  if (e != E) fail(sub(where, "e"), std::to_string(e) + " outputs, expected " + std::to_string(E));
  if (names(j["inputs"], sub(where, "inputs"), static_cast<size_t>(D)) != inputs)
    fail(sub(where, "inputs"), "names do not match the model's state names");
  if (names(j["outputs"], sub(where, "outputs"), static_cast<size_t>(E)) != outputs)
    fail(sub(where, "outputs"), "names do not match the expected outputs");
  Eigen::MatrixXd X = matrix(j["X"], sub(where, "X"), n, D);
  Eigen::MatrixXd Y = matrix(j["Y"], sub(where, "Y"), n, E);
  Eigen::VectorXd mean = numbers(j["mean"], sub(where, "mean"), E);
  gp::GpHyper h{Eigen::MatrixXd(E, D), numbers(j["log_sf"], sub(where, "log_sf"), E),
                numbers(j["log_sn"], sub(where, "log_sn"), E)};
  const json& le = j["log_ell"];
  if (!le.is_array() || static_cast<int>(le.size()) != E)
    fail(sub(where, "log_ell"), "expected an array of " + std::to_string(E) + " arrays");
  for (int a = 0; a < E; ++a)
    h.log_ell.row(a) = numbers(le[static_cast<size_t>(a)], sub(where, "log_ell[" + std::to_string(a) + "]"), D).transpose();
  auto bad_range = [](const Eigen::VectorXd& v) { return (v.array().abs() >= 300).any(); };
  if (bad_range(h.log_sf) || bad_range(h.log_sn) || (h.log_ell.array().abs() >= 300).any())
    fail(where, "log hyper-parameters out of range (|log| must be < 300)");
  const Eigen::VectorXd jitter = numbers(j["jitter"], sub(where, "jitter"), E);
  if ((jitter.array() < 0).any()) fail(sub(where, "jitter"), "negative jitter");
  const json& jc = j["chol"];
  const json& ji = j["inv_gram"];
  if (!jc.is_array() || static_cast<int>(jc.size()) != E) fail(sub(where, "chol"), "expected " + std::to_string(E) + " factors");
  if (!ji.is_array() || static_cast<int>(ji.size()) != E) fail(sub(where, "inv_gram"), "expected " + std::to_string(E) + " matrices");
  std::vector<Eigen::MatrixXd> L(static_cast<size_t>(E)), Ki(static_cast<size_t>(E));
  for (int a = 0; a < E; ++a) {
    const std::string wa = sub(where, "chol[" + std::to_string(a) + "]");
    L[static_cast<size_t>(a)] = packed(jc[static_cast<size_t>(a)], wa, n);
    if (!(L[static_cast<size_t>(a)].diagonal().array() > 0).all())
      fail(wa, "not a Cholesky factor of a positive definite matrix (a diagonal entry is <= 0)");
    Ki[static_cast<size_t>(a)] = packed(ji[static_cast<size_t>(a)], sub(where, "inv_gram[" + std::to_string(a) + "]"), n);
  }
  const Eigen::MatrixXd beta = matrix(j["beta"], sub(where, "beta"), n, E);
  const json& t = j["training"];
  only(t, sub(where, "training"), {"pool", "selection", "covering_radius", "nlml"});
  rec.pool = integer(t["pool"], sub(where, "training.pool"), 0, 1 << 30);
  rec.selection = string(t["selection"], sub(where, "training.selection"));
  rec.covering_radius = number(t["covering_radius"], sub(where, "training.covering_radius"));
  const Eigen::VectorXd nl = numbers(t["nlml"], sub(where, "training.nlml"), E);
  rec.nlml.assign(nl.data(), nl.data() + nl.size());

  std::shared_ptr<const gp::GpModel> g;
  try {
    g = std::make_shared<const gp::GpModel>(std::move(X), std::move(Y), std::move(h), std::move(mean));
  } catch (const Error& e) {
    fail(where, e.what());
  }
  for (int a = 0; a < E; ++a) {
    const std::string s = std::to_string(a);
    if (std::abs(g->jitter(a) - jitter(a)) > 1e-8 * std::max(1.0, jitter(a)))
      fail(sub(where, "jitter[" + s + "]"), "does not match the jitter the stored data need: the file is corrupt");
    Eigen::MatrixXd Lr = g->chol(a);
    Lr.triangularView<Eigen::StrictlyUpper>().setZero();
    same(L[static_cast<size_t>(a)], Lr, sub(where, "chol[" + s + "]"), "Cholesky factor");
    Eigen::MatrixXd Kr = g->inv_gram(a);
    Kr.triangularView<Eigen::StrictlyUpper>().setZero();
    same(Ki[static_cast<size_t>(a)], Kr, sub(where, "inv_gram[" + s + "]"), "inverse Gram matrix");
  }
  same(beta, g->beta(), sub(where, "beta"), "weight matrix beta");
  return g;
}

std::vector<learn::GpmpHyper> read_gpmp(const json& j, const std::string& where,
                                        const std::vector<std::string>& dofs) {
  if (!j.is_array() || j.size() != dofs.size())
    fail(where, "expected an array of " + std::to_string(dofs.size()) + " entries");
  std::vector<learn::GpmpHyper> out;
  for (size_t i = 0; i < dofs.size(); ++i) {
    const std::string w = where + "[" + std::to_string(i) + "]";
    only(j[i], w, {"dof", "log_ell", "log_sf", "log_sn_pos", "log_sn_vel"});
    if (string(j[i]["dof"], w + ".dof") != dofs[i]) fail(w + ".dof", "does not name '" + dofs[i] + "'");
    learn::GpmpHyper h;
    h.log_ell = number(j[i]["log_ell"], w + ".log_ell");
    h.log_sf = number(j[i]["log_sf"], w + ".log_sf");
    h.log_sn_pos = number(j[i]["log_sn_pos"], w + ".log_sn_pos");
    h.log_sn_vel = number(j[i]["log_sn_vel"], w + ".log_sn_vel");
    out.push_back(h);
  }
  return out;
}


void check_cov(const Eigen::MatrixXd& P, const std::string& where) {
  if ((P - P.transpose()).cwiseAbs().maxCoeff() > 1e-12 * std::max(1.0, P.cwiseAbs().maxCoeff()))
    fail(where, "not symmetric");
  Eigen::LLT<Eigen::MatrixXd> llt(P);
  if (llt.info() != Eigen::Success) fail(where, "not positive definite");
}

bool boolean(const json& j, const std::string& where) {
  if (!j.is_boolean()) fail(where, std::string("expected true or false, got ") + type_name(j));
  return j.get<bool>();
}

// The state layout: the "state_layout" object or, in files written before it (schema 2 too),
// the separate keys "state", "phase_in_state", "phase_rate_in_state" and "style_dims" with the
// joint count of dims.joints; one form or the other, not both.
StateLayout read_layout(const json& j, int joints) {
  static constexpr const char* kOld[] = {"state", "phase_in_state", "phase_rate_in_state", "style_dims"};
  StateLayout L;
  if (j.contains("state_layout")) {
    for (const char* k : kOld)
      if (j.contains(k)) fail(k, "not with \"state_layout\" (it replaces the separate state keys)");
    const json& o = j["state_layout"];
    only(o, "state_layout", {"joints", "velocities", "phase", "rate", "style"});
    L.joints = integer(o["joints"], "state_layout.joints", 1, 10000);
    if (L.joints != joints)
      fail("state_layout.joints", std::to_string(L.joints) + ", but dims.joints is " + std::to_string(joints));
    L.velocities = boolean(o["velocities"], "state_layout.velocities");
    L.phase = boolean(o["phase"], "state_layout.phase");
    L.rate = boolean(o["rate"], "state_layout.rate");
    L.style = integer(o["style"], "state_layout.style", 0, StateLayout::kMaxStyle);
    if (const std::string e = L.validate(); !e.empty()) fail("state_layout", e);
    return L;
  }
  bool any = false;
  for (const char* k : kOld) any = any || j.contains(k);
  if (!any) fail("state_layout", "missing");
  for (const char* k : kOld)
    if (!j.contains(k)) fail("", std::string("missing field '") + k + "' (or \"state_layout\" instead)");
  L.joints = joints;
  const std::string st = string(j["state"], "state");
  if (st == "positions") L.velocities = false;
  else if (st == "positions+velocities") L.velocities = true;
  else fail("state", "'" + st + "' is neither \"positions\" nor \"positions+velocities\"");
  L.phase = boolean(j["phase_in_state"], "phase_in_state");
  L.rate = boolean(j["phase_rate_in_state"], "phase_rate_in_state");
  if (L.rate && !L.phase) fail("phase_rate_in_state", "a phase rate needs the phase in the state");
  L.style = integer(j["style_dims"], "style_dims", 0, StateLayout::kMaxStyle);
  if (L.style > 0 && !L.rate) fail("style_dims", "a style state needs the phase and its rate in the state");
  return L;
}

}  // namespace

void Bundle::check() const {
  require(!human_dofs.empty() && !robot_dofs.empty(), "model: no human or robot degrees of freedom");
  require(period > 0 && std::isfinite(period), "model: the step period must be > 0");
  require(!tasks.empty(), "model: no task");
  const std::string bad_layout = layout.validate();
  require(bad_layout.empty(), "model: state layout: " + bad_layout);
  require(layout.joints == joints(), "model: the state layout has " + std::to_string(layout.joints) +
                                         " joints, the robot " + std::to_string(joints()));
  const int D = layout.dim(), F = obs_dim();
  std::set<std::string> labels;
  for (const auto& t : tasks) {
    require(!t.label.empty() && labels.insert(t.label).second, "model: task labels must be non-empty and unique");
    require(t.filter != nullptr, "model: task '" + t.label + "' has no filter model");
    require(t.filter->state_dim() == D && t.filter->obs_dim() == F,
            "model: task '" + t.label + "' has other dimensions than the model");
    require(t.style_variance_kept >= 0 && t.style_variance_kept <= 1 + 1e-12,
            "model: task '" + t.label + "': style_variance_kept must be in [0, 1]");
    require(t.initial_mean.size() == D && t.initial_cov.rows() == D && t.initial_cov.cols() == D &&
                t.initial_mean.allFinite() && t.initial_cov.allFinite(),
            "model: task '" + t.label + "': bad initial belief");
    require(t.human_gpmp.size() == human_dofs.size() && t.robot_gpmp.size() == robot_dofs.size(),
            "model: task '" + t.label + "': GPMP hyper-parameters do not match the DoFs");
  }
}

json bundle_to_json(const Bundle& b, const json& recognizer) {
  b.check();
  require(recognizer.is_null() || recognizer.is_object(), "model file: recognizer: expected null or an object");
  const StateLayout& L = b.layout;
  const auto sn = L.names(b.robot_dofs);
  json j;
  j["format"] = "tandem-model";
  j["schema_version"] = kBundleSchemaVersion;
  j["dims"] = {{"state", L.dim()}, {"observation", b.obs_dim()}, {"joints", b.joints()}};
  j["state_layout"] = {{"joints", L.joints}, {"velocities", L.velocities}, {"phase", L.phase},
                       {"rate", L.rate}, {"style", L.style}};
  j["state_names"] = sn;
  j["human"] = {{"dofs", b.human_dofs}, {"unit", b.human_unit}};
  j["robot"] = {{"joints", b.robot_dofs}, {"unit", b.robot_unit}, {"velocity_unit", b.robot_unit + "/s"}};
  j["period_s"] = b.period;
  j["tasks"] = json::array();
  for (const auto& t : b.tasks) {
    json tj;
    tj["label"] = t.label;
    tj["demonstrations"] = t.demonstrations;
    tj["mean_duration_s"] = t.mean_duration;
    tj["estimated_step_us"] = t.estimated_step_us;
    json tg = json::array();
    for (const filter::Targets x : t.filter->targets()) tg.push_back(target_name(x));
    tj["targets"] = tg;
    if (t.noise_inflation != 1.0) tj["noise_inflation"] = t.noise_inflation;  // optional (default 1)
    if (t.filter->advanced_inputs()) tj["f_advanced_inputs"] = true;  // optional (default false)
    if (t.filter->progressive().on())  // optional (default: the plain update)
      tj["progressive_update"] = {{"max_steps", t.filter->progressive().max_steps},
                                  {"ratio", t.filter->progressive().ratio}};
    tj["style_variance_kept"] = t.style_variance_kept;
    tj["initial_mean"] = vec_json(t.initial_mean);
    tj["initial_cov"] = matrix_json(t.initial_cov);
    tj["f"] = gp_json(t.filter->f(), sn, f_output_names(sn, t.filter->targets()), t.f_record);
    tj["h"] = gp_json(t.filter->h(), sn, b.human_dofs, t.h_record);
    tj["gpmp"] = {{"human", gpmp_json(t.human_gpmp, b.human_dofs)},
                  {"robot", gpmp_json(t.robot_gpmp, b.robot_dofs)}};
    j["tasks"].push_back(std::move(tj));
  }
  const TrainingSettings& s = b.training;
  j["training"] = {{"budget_us", s.budget_us},       {"max_points", s.max_points},
                   {"stride", s.stride},             {"ns_per_flop", s.ns_per_flop},
                   {"ns_per_exp", s.ns_per_exp},     {"overhead_us", s.overhead_us},
                   {"gpmp_grid", s.gpmp_grid},       {"gpmp_restarts", s.gpmp_restarts},
                   {"gp_restarts", s.gp_restarts}};
  json inputs = json::array();
  for (const auto& f : b.provenance.inputs)
    inputs.push_back({{"path", f.path}, {"bytes", f.bytes}, {"fnv1a64", f.fnv1a64}});
  j["provenance"] = {{"tool", b.provenance.tool},
                     {"command", b.provenance.command},
                     {"created_utc", b.provenance.created_utc},
                     {"inputs", inputs}};
  j["recognizer"] = recognizer;
  return j;
}

Bundle bundle_from_json(const json& j, json* recognizer) {
  if (!j.is_object()) fail("(top level)", std::string("expected an object, got ") + type_name(j));
  if (!j.contains("format") || !j["format"].is_string() || j["format"].get<std::string>() != "tandem-model")
    fail("format", "not a tandem model file (expected \"format\": \"tandem-model\")");
  if (!j.contains("schema_version")) fail("schema_version", "missing");
  const int version = integer(j["schema_version"], "schema_version", -1000000, 1000000);
  if (version != kBundleSchemaVersion)
    fail("schema_version", "version " + std::to_string(version) + " is not supported (this tandem reads version " +
                               std::to_string(kBundleSchemaVersion) + ")");
  only(j, "", {"format", "schema_version", "dims", "state_layout", "state", "phase_in_state", "phase_rate_in_state",
               "style_dims", "state_names", "human", "robot", "period_s", "tasks", "training", "provenance",
               "recognizer"},
       {"state_layout", "state", "phase_in_state", "phase_rate_in_state", "style_dims"});  // read_layout
  Bundle b;
  const json& dims = j["dims"];
  only(dims, "dims", {"state", "observation", "joints"});
  const int D = integer(dims["state"], "dims.state", 1, 10000);
  const int F = integer(dims["observation"], "dims.observation", 1, 10000);
  const int J = integer(dims["joints"], "dims.joints", 1, 10000);
  b.layout = read_layout(j, J);
  if (D != b.layout.dim())
    fail("dims.state", std::to_string(D) + " does not fit " + std::to_string(J) + " joints with a " +
                           b.layout.describe() + " state");
  const json& hu = j["human"];
  only(hu, "human", {"dofs", "unit"});
  b.human_dofs = names(hu["dofs"], "human.dofs", static_cast<size_t>(F));
  b.human_unit = string(hu["unit"], "human.unit");
  const json& ro = j["robot"];
  only(ro, "robot", {"joints", "unit", "velocity_unit"});
  b.robot_dofs = names(ro["joints"], "robot.joints", static_cast<size_t>(J));
  b.robot_unit = string(ro["unit"], "robot.unit");
  string(ro["velocity_unit"], "robot.velocity_unit");
  const auto sn = b.layout.names(b.robot_dofs);
  if (names(j["state_names"], "state_names", static_cast<size_t>(D)) != sn)
    fail("state_names", "do not match the robot joints and the state kind");
  b.period = number(j["period_s"], "period_s");
  if (!(b.period > 0)) fail("period_s", "must be > 0");

  const json& tasks = j["tasks"];
  if (!tasks.is_array() || tasks.empty()) fail("tasks", "expected a non-empty array");
  for (size_t i = 0; i < tasks.size(); ++i) {
    const std::string w = "tasks[" + std::to_string(i) + "]";
    const json& tj = tasks[i];
    only(tj, w, {"label", "demonstrations", "mean_duration_s", "estimated_step_us", "targets",
                 "style_variance_kept", "initial_mean", "initial_cov", "f", "h", "gpmp", "noise_inflation",
          "progressive_update", "f_advanced_inputs"},
         {"noise_inflation", "progressive_update", "f_advanced_inputs"});
    TaskModel t;
    t.label = string(tj["label"], w + ".label");
    if (t.label.empty()) fail(w + ".label", "empty");
    for (const auto& o : b.tasks)
      if (o.label == t.label) fail(w + ".label", "'" + t.label + "' appears twice");
    t.demonstrations = integer(tj["demonstrations"], w + ".demonstrations", 1, 1 << 30);
    t.mean_duration = number(tj["mean_duration_s"], w + ".mean_duration_s");
    t.estimated_step_us = number(tj["estimated_step_us"], w + ".estimated_step_us");
    const json& tg = tj["targets"];
    if (!tg.is_array() || tg.size() != static_cast<size_t>(D))
      fail(w + ".targets", "expected an array of " + std::to_string(D) + " \"delta\" / \"absolute\" / \"advance\" strings");
    std::vector<filter::Targets> targets;
    for (size_t k = 0; k < tg.size(); ++k) {
      const std::string v = string(tg[k], w + ".targets[" + std::to_string(k) + "]");
      if (v != "delta" && v != "absolute" && v != "advance")
        fail(w + ".targets[" + std::to_string(k) + "]", "'" + v + "' is not \"delta\", \"absolute\" or \"advance\"");
      if (v == "advance" && (static_cast<int>(k) != b.layout.phase_index() || b.layout.rate_index() < 0))
        fail(w + ".targets[" + std::to_string(k) + "]", "\"advance\" needs the phase rate as the next state component");
      targets.push_back(v == "delta" ? filter::Targets::delta : v == "advance" ? filter::Targets::advance : filter::Targets::absolute);
    }
    if (tj.contains("noise_inflation")) {
      t.noise_inflation = number(tj["noise_inflation"], w + ".noise_inflation");
      if (!(t.noise_inflation >= 1.0)) fail(w + ".noise_inflation", "must be >= 1");
    }
    t.style_variance_kept = number(tj["style_variance_kept"], w + ".style_variance_kept");
    if (!(t.style_variance_kept >= 0 && t.style_variance_kept <= 1 + 1e-12))
      fail(w + ".style_variance_kept", "must be in [0, 1]");
    t.initial_mean = numbers(tj["initial_mean"], w + ".initial_mean", D);
    t.initial_cov = matrix(tj["initial_cov"], w + ".initial_cov", D, D);
    check_cov(t.initial_cov, w + ".initial_cov");
    auto f = read_gp(tj["f"], w + ".f", sn, f_output_names(sn, targets), t.f_record);
    auto h = read_gp(tj["h"], w + ".h", sn, b.human_dofs, t.h_record);
    {
      bool advanced = false;  // optional (old files: f reads ξ_{k−1})
      if (tj.contains("f_advanced_inputs")) {
        if (!tj["f_advanced_inputs"].is_boolean()) fail(w + ".f_advanced_inputs", "expected true or false");
        advanced = tj["f_advanced_inputs"].get<bool>();
        if (advanced && std::find(targets.begin(), targets.end(), filter::Targets::advance) == targets.end())
          fail(w + ".f_advanced_inputs", "needs an \"advance\" target (a phase and its rate)");
      }
      auto fm = std::make_shared<filter::GpAdfModel>(f, h, std::move(targets), advanced);
      if (tj.contains("progressive_update")) {  // optional (old files: the plain update)
        const json& pu = tj["progressive_update"];
        only(pu, w + ".progressive_update", {"max_steps", "ratio"});
        filter::ProgressiveUpdate p;
        p.max_steps = integer(pu["max_steps"], w + ".progressive_update.max_steps", 1, 64);
        p.ratio = number(pu["ratio"], w + ".progressive_update.ratio");
        if (!(p.ratio > 0.0)) fail(w + ".progressive_update.ratio", "must be > 0");
        fm->set_progressive(p);
      }
      t.filter = std::move(fm);
    }
    const json& gm = tj["gpmp"];
    only(gm, w + ".gpmp", {"human", "robot"});
    t.human_gpmp = read_gpmp(gm["human"], w + ".gpmp.human", b.human_dofs);
    t.robot_gpmp = read_gpmp(gm["robot"], w + ".gpmp.robot", b.robot_dofs);
    b.tasks.push_back(std::move(t));
  }
  const json& tr = j["training"];
  only(tr, "training", {"budget_us", "max_points", "stride", "ns_per_flop", "ns_per_exp",
                        "overhead_us", "gpmp_grid", "gpmp_restarts", "gp_restarts"});
  b.training.budget_us = number(tr["budget_us"], "training.budget_us");
  b.training.max_points = integer(tr["max_points"], "training.max_points", 0, 1 << 30);
  b.training.stride = integer(tr["stride"], "training.stride", 1, 1 << 20);
  b.training.ns_per_flop = number(tr["ns_per_flop"], "training.ns_per_flop");
  b.training.ns_per_exp = number(tr["ns_per_exp"], "training.ns_per_exp");
  b.training.overhead_us = number(tr["overhead_us"], "training.overhead_us");
  b.training.gpmp_grid = integer(tr["gpmp_grid"], "training.gpmp_grid", 0, 1 << 20);
  b.training.gpmp_restarts = integer(tr["gpmp_restarts"], "training.gpmp_restarts", 0, 1000);
  b.training.gp_restarts = integer(tr["gp_restarts"], "training.gp_restarts", 0, 1000);
  const json& pv = j["provenance"];
  only(pv, "provenance", {"tool", "command", "created_utc", "inputs"});
  b.provenance.tool = string(pv["tool"], "provenance.tool");
  b.provenance.command = string(pv["command"], "provenance.command");
  b.provenance.created_utc = string(pv["created_utc"], "provenance.created_utc");
  if (!pv["inputs"].is_array()) fail("provenance.inputs", "expected an array");
  for (size_t i = 0; i < pv["inputs"].size(); ++i) {
    const std::string w = "provenance.inputs[" + std::to_string(i) + "]";
    const json& f = pv["inputs"][i];
    only(f, w, {"path", "bytes", "fnv1a64"});
    InputFile in;
    in.path = string(f["path"], w + ".path");
    if (!f["bytes"].is_number_unsigned()) fail(w + ".bytes", "expected a non-negative integer");
    in.bytes = f["bytes"].get<std::uint64_t>();
    in.fnv1a64 = string(f["fnv1a64"], w + ".fnv1a64");
    b.provenance.inputs.push_back(in);
  }
  const json& rec = j["recognizer"];
  if (!rec.is_null() && !rec.is_object())
    fail("recognizer", std::string("expected null or an object, got ") + type_name(rec));
  // Parsed and checked against the bundle by the recognise stage (recognise/model_file.hpp).
  if (recognizer) *recognizer = rec;
  try {
    b.check();
  } catch (const Error& e) {
    fail("(model)", e.what());
  }
  return b;
}

void save_bundle(const Bundle& b, const std::string& path) { write_model_json(bundle_to_json(b), path); }

Bundle load_bundle(const std::string& path) {
  const json j = read_model_json(path);
  try {
    return bundle_from_json(j);
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
}

void write_model_json(const json& j, const std::string& path) {
  const std::string text = j.dump(1) + "\n";
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary);
    require(static_cast<bool>(out), "cannot write '" + tmp + "'");
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    require(static_cast<bool>(out), "error while writing '" + tmp + "'");
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  require(!ec, "cannot rename '" + tmp + "' to '" + path + "': " + ec.message());
}

json read_model_json(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  require(static_cast<bool>(in), path + ": cannot open the model file");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, and out_of_range for a number that overflows (1E999)
    throw Error(path + ": model file: not valid JSON (truncated or damaged?): " + e.what());
  }
  return j;
}

InputFile describe_input(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  require(static_cast<bool>(in), "cannot read '" + path + "'");
  std::uint64_t h = 1469598103934665603ull, n = 0;
  char buf[65536];
  while (in) {
    in.read(buf, sizeof buf);
    const std::streamsize got = in.gcount();
    for (std::streamsize i = 0; i < got; ++i) {
      h ^= static_cast<unsigned char>(buf[i]);
      h *= 1099511628211ull;
    }
    n += static_cast<std::uint64_t>(got);
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(h));
  return {path, n, hex};
}

}  // namespace tandem::model
