// The model file's JSON writer (docs/model.md, "Bundle schema"): a checked bundle as JSON, its
// matrices as little-endian doubles in base64. The reader is bundle_json_reader.cpp.
#include <cstdint>
#include <cstring>
#include <vector>

#include "tandem/core/base64.hpp"
#include "tandem/core/error.hpp"
#include "tandem/gp/gp_model.hpp"
#include "tandem/model/bundle_json.hpp"

namespace tandem::model {
using nlohmann::json;

namespace {

const char* target_name(filter::Targets t) {
  return t == filter::Targets::delta ? "delta" : t == filter::Targets::advance ? "advance" : "absolute";
}

void put_f64(std::vector<unsigned char>& bytes, double v) {
  std::uint64_t u;
  std::memcpy(&u, &v, 8);
  for (int k = 0; k < 8; ++k) bytes.push_back(static_cast<unsigned char>(u >> (8 * k)));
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
  if (g.sparse()) {  // optional: FITC, X the inducing inputs, Y the data's targets
    j["posterior"] = "fitc";
    j["n_data"] = g.n_data();
    j["X_data"] = matrix_json(g.data_inputs());
  }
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

}  // namespace

json bundle_to_json(const Bundle& b, const json& recognizer) {
  b.check();
  require(recognizer.is_null() || recognizer.is_object(), "model file: recognizer: expected null or an object");
  const auto sn = b.layout.names(b.robot_dofs);
  json j;
  j["format"] = "tandem-model";
  j["schema_version"] = kBundleSchemaVersion;
  const StateLayout& L = b.layout;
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
    if (t.rate_walk > 0.0) tj["rate_walk"] = t.rate_walk;  // optional (default 0: a constant rate)
    if (t.nis_scale != 1.0) tj["nis_scale"] = t.nis_scale;  // optional (default 1)
    if (t.novelty_variance > 0.0)  // optional (default: independent χ²_F samples)
      tj["novelty_noise"] = {{"variance", t.novelty_variance}, {"autocorrelation", t.novelty_autocorrelation}};
    if (t.filter->advanced_inputs()) tj["f_advanced_inputs"] = true;  // optional (default false)
    if (t.cost_measured) {  // optional: the cost model measured at training (cost_calibration.hpp)
      json samples = json::array();
      for (const CostSample& x : t.cost_samples) samples.push_back({x.n_f, x.n_h, x.measured_us, x.counted_us});
      tj["step_cost"] = {{"ns_per_flop", t.step_cost.ns_per_flop}, {"ns_per_exp", t.step_cost.ns_per_exp},
                         {"overhead_us", t.step_cost.overhead_us}, {"samples", samples}};
    }
    if (t.filter->progressive().on())  // optional (default: the plain update)
      tj["progressive_update"] = {{"max_steps", t.filter->progressive().max_steps},
                                  {"ratio", t.filter->progressive().ratio}};
    if (const filter::RateModes& rm = t.filter->rate_modes(); rm.on()) {  // optional (default: one filter)
      json walks = json::array(), extra = json::array(), initial = json::array(), transition = json::array();
      for (size_t j = 0; j < static_cast<size_t>(rm.count); ++j) {
        walks.push_back(rm.walk[j]);
        extra.push_back(rm.extra_var[j]);
        initial.push_back(rm.initial[j]);
        json row = json::array();
        for (size_t i = 0; i < static_cast<size_t>(rm.count); ++i) row.push_back(rm.transition[j][i]);
        transition.push_back(row);
      }
      tj["rate_modes"] = {{"walks", walks}, {"extra_var", extra}, {"transition", transition}, {"initial", initial}};
    }
    if (t.filter->observation_step_limit().size())  // optional (default: no jump test)
      tj["observation_step_limit"] = vec_json(t.filter->observation_step_limit());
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
  if (s.shared_length_scales) j["training"]["shared_length_scales"] = true;  // optional (default false)
  if (s.sparse) j["training"]["sparse"] = true;                                // optional (default false)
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

}  // namespace tandem::model
