// The C facade (include/tandem/tandem.h), its GP, filter and model entry points: each validates
// its arguments, catches every exception and turns it into a status code plus a per-thread
// message (c_api_handles.hpp). The tracker and the online recognizer: tandem_tracker_api.cpp.
#include <Eigen/Eigenvalues>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "c_api_handles.hpp"
#include "tandem/io/demonstration.hpp"
#include "tandem/recognise/novelty_monitor.hpp"

using tandem::c_api::fail;
using tandem::c_api::g_last_error;
using tandem::c_api::guarded;
using tandem::c_api::read;
using tandem::c_api::RowMajor;

extern "C" {

const char* tandem_last_error(void) { return g_last_error.c_str(); }

const char* tandem_version(void) { return TANDEM_VERSION; }

int tandem_abi_version(void) { return TANDEM_ABI_VERSION; }

int tandem_gp_create(int n, int d, int e, const double* X, const double* Y, const double* mean,
                     const double* log_ell, const double* log_sf, const double* log_sn,
                     tandem_gp** out) {
  return guarded([&] {
    if (!out) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_gp_create: out is NULL");
    *out = nullptr;
    if (n < 1 || d < 1 || e < 1)
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_gp_create: n, d and e must be >= 1");
    if (!X || !Y || !log_ell || !log_sf || !log_sn)
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_gp_create: X, Y, log_ell, log_sf and log_sn must not be NULL");
    tandem::gp::GpHyper h{read(log_ell, e, d), read(log_sf, e, 1), read(log_sn, e, 1)};
    Eigen::VectorXd m = mean ? Eigen::VectorXd(read(mean, e, 1)) : Eigen::VectorXd::Zero(e);
    auto gp = std::make_unique<tandem_gp>(
        tandem::gp::GpModel(read(X, n, d), read(Y, n, e), std::move(h), std::move(m)));
    *out = gp.release();
    return static_cast<int>(TANDEM_OK);
  });
}

void tandem_gp_destroy(tandem_gp* gp) { delete gp; }

int tandem_gp_dims(const tandem_gp* gp, int* n, int* d, int* e) {
  if (!gp) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_gp_dims: gp is NULL");
  if (n) *n = gp->model.n();
  if (d) *d = gp->model.d();
  if (e) *e = gp->model.e();
  g_last_error.clear();
  return TANDEM_OK;
}

int tandem_gp_predict(const tandem_gp* gp, const double* x, double* mean_out, double* var_out) {
  return guarded([&] {
    if (!gp || !x || !mean_out || !var_out)
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_gp_predict: NULL argument");
    const int d = gp->model.d(), e = gp->model.e();
    const Eigen::Map<const Eigen::VectorXd> xv(x, d);
    if (!xv.allFinite()) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_gp_predict: x contains NaN or Inf");
    Eigen::VectorXd m(e), v(e);
    gp->model.predict(xv, m, v);
    Eigen::Map<Eigen::VectorXd>(mean_out, e) = m;
    Eigen::Map<Eigen::VectorXd>(var_out, e) = v;
    return static_cast<int>(TANDEM_OK);
  });
}

int tandem_gp_moments(tandem_gp* gp, const double* mu, const double* Sigma, int with_noise,
                      double* M, double* V, double* C) {
  return guarded([&] {
    if (!gp || !mu || !Sigma || !M || !V || !C)
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_gp_moments: NULL argument");
    const int d = gp->model.d(), e = gp->model.e();
    gp->mu = Eigen::Map<const Eigen::VectorXd>(mu, d);
    gp->Sigma = Eigen::Map<const RowMajor>(Sigma, d, d);
    if (!gp->mu.allFinite() || !gp->Sigma.allFinite())
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_gp_moments: mu or Sigma contains NaN or Inf");
    const tandem::filter::MomentStatus st = tandem::filter::moments(
        gp->model, gp->ws, gp->mu, gp->Sigma, with_noise != 0, gp->M, gp->V, gp->C);
    if (!st.ok()) return fail(TANDEM_E_NUMERICAL, "tandem_gp_moments: Sigma is not positive semi-definite");
    Eigen::Map<Eigen::VectorXd>(M, e) = gp->M;
    Eigen::Map<RowMajor>(V, e, e) = gp->V;
    Eigen::Map<RowMajor>(C, d, e) = gp->C;
    return static_cast<int>(TANDEM_OK);
  });
}

int tandem_filter_create(const tandem_gp* f, const tandem_gp* h, int delta_targets,
                         tandem_filter** out) {
  return guarded([&] {
    if (!out) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_filter_create: out is NULL");
    *out = nullptr;
    if (!f || !h) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_filter_create: f or h is NULL");
    const int D = f->model.d();
    if (f->model.e() != D || h->model.d() != D)
      return fail(TANDEM_E_INVALID_ARGUMENT,
                  "tandem_filter_create: f must map D -> D and h must take D inputs (f is " +
                      std::to_string(D) + " -> " + std::to_string(f->model.e()) + ", h takes " +
                      std::to_string(h->model.d()) + ")");
    auto flt = std::make_unique<tandem_filter>(tandem::filter::GpAdfModel(
        std::make_shared<const tandem::gp::GpModel>(f->model),
        std::make_shared<const tandem::gp::GpModel>(h->model),
        delta_targets ? tandem::filter::Targets::delta : tandem::filter::Targets::absolute));
    *out = flt.release();
    return static_cast<int>(TANDEM_OK);
  });
}

int tandem_filter_create_ex(const tandem_gp* f, const tandem_gp* h, const int* targets,
                            int advanced_inputs, tandem_filter** out) {
  return guarded([&] {
    if (!out) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_filter_create_ex: out is NULL");
    *out = nullptr;
    if (!f || !h || !targets)
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_filter_create_ex: f, h or targets is NULL");
    const int D = f->model.d();
    if (f->model.e() != D || h->model.d() != D)
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_filter_create_ex: f must map D -> D and h must take D inputs");
    std::vector<tandem::filter::Targets> per(static_cast<size_t>(D));
    for (int i = 0; i < D; ++i) {
      if (targets[i] == TANDEM_TARGET_DELTA) per[static_cast<size_t>(i)] = tandem::filter::Targets::delta;
      else if (targets[i] == TANDEM_TARGET_ABSOLUTE) per[static_cast<size_t>(i)] = tandem::filter::Targets::absolute;
      else if (targets[i] == TANDEM_TARGET_ADVANCE) per[static_cast<size_t>(i)] = tandem::filter::Targets::advance;
      else
        return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_filter_create_ex: targets[" + std::to_string(i) + "] = " +
                                                   std::to_string(targets[i]) + " is no tandem_target");
    }
    auto flt = std::make_unique<tandem_filter>(tandem::filter::GpAdfModel(
        std::make_shared<const tandem::gp::GpModel>(f->model), std::make_shared<const tandem::gp::GpModel>(h->model),
        std::move(per), advanced_inputs != 0));
    *out = flt.release();
    return static_cast<int>(TANDEM_OK);
  });
}

int tandem_filter_reset(tandem_filter* flt, const double* m0, const double* P0) {
  return guarded([&] {
    if (!flt || !m0 || !P0) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_filter_reset: NULL argument");
    const int D = flt->model.state_dim();
    const Eigen::VectorXd m = Eigen::Map<const Eigen::VectorXd>(m0, D);
    const Eigen::MatrixXd P = Eigen::Map<const RowMajor>(P0, D, D);
    if (!m.allFinite() || !P.allFinite())
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_filter_reset: m0 or P0 contains NaN or Inf");
    if ((P - P.transpose()).cwiseAbs().maxCoeff() > 1e-9 * (1.0 + P.cwiseAbs().maxCoeff()))
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_filter_reset: P0 is not symmetric");
    if (Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(P).eigenvalues().minCoeff() <
        -1e-12 * (1.0 + P.cwiseAbs().maxCoeff()))
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_filter_reset: P0 is not positive semi-definite");
    flt->tracker.reset(m, P);
    return static_cast<int>(TANDEM_OK);
  });
}

int tandem_filter_step(tandem_filter* flt, const double* pi, const double* Sigma_pi,
                       double* m_out, double* P_out) {
  return guarded([&] {
    if (!flt || !pi || !Sigma_pi || !m_out || !P_out)
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_filter_step: NULL argument");
    const int D = flt->model.state_dim(), F = flt->model.obs_dim();
    flt->pi = Eigen::Map<const Eigen::VectorXd>(pi, F);
    flt->Sigma_pi = Eigen::Map<const RowMajor>(Sigma_pi, F, F);
    if (!flt->pi.allFinite() || !flt->Sigma_pi.allFinite())
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_filter_step: pi or Sigma_pi contains NaN or Inf");
    const tandem::filter::StepResult r = flt->tracker.update(flt->pi, flt->Sigma_pi);
    const bool gated = r.code == tandem::filter::StepCode::gated;  // the belief is the prediction
    if (!r.ok() && !gated)
      return fail(TANDEM_E_NUMERICAL, "tandem_filter_step: step failed (code " +
                                          std::to_string(static_cast<int>(r.code)) +
                                          "); the belief is kept");
    Eigen::Map<Eigen::VectorXd>(m_out, D) = flt->tracker.mean();
    Eigen::Map<RowMajor>(P_out, D, D) = flt->tracker.cov();
    return static_cast<int>(gated ? TANDEM_GATED : TANDEM_OK);
  });
}

int tandem_filter_set_gate(tandem_filter* flt, double false_alarm, long reacquire_steps) {
  return guarded([&] {
    if (!flt) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_filter_set_gate: flt is NULL");
    const tandem::filter::InnovationGate g{false_alarm, reacquire_steps, flt->tracker.gate().nis_scale,
                                           flt->tracker.gate().jump_factor, flt->tracker.gate().phase_slip};
    if (const std::string e = g.validate(); !e.empty())
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_filter_set_gate: the " + e);
    flt->tracker.set_gate(g);
    return static_cast<int>(TANDEM_OK);
  });
}

int tandem_filter_gate_counts(const tandem_filter* flt, long* gated, long* reacquisitions) {
  if (!flt) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_filter_gate_counts: flt is NULL");
  if (gated) *gated = flt->tracker.gated();
  if (reacquisitions) *reacquisitions = flt->tracker.reacquisitions();
  g_last_error.clear();
  return TANDEM_OK;
}

void tandem_filter_destroy(tandem_filter* flt) { delete flt; }

int tandem_model_load(const char* path, tandem_model** out) {
  return guarded([&] {
    if (!out) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_model_load: out is NULL");
    *out = nullptr;
    if (!path) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_model_load: path is NULL");
    auto m = std::make_unique<tandem_model>();
    try {
      tandem::recognise::ModelFile file = tandem::recognise::load_model(path);
      m->bundle = std::move(file.bundle);
      m->recognizer = std::move(file.recognizer);
      m->state_names = m->bundle.layout.names(m->bundle.robot_dofs);
    } catch (const tandem::Error& e) {
      return fail(TANDEM_E_IO, e.what());
    }
    *out = m.release();
    return static_cast<int>(TANDEM_OK);
  });
}

int tandem_model_dims(const tandem_model* model, int* state_dim, int* obs_dim, int* tasks) {
  if (!model) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_model_dims: model is NULL");
  if (state_dim) *state_dim = model->bundle.layout.dim();
  if (obs_dim) *obs_dim = model->bundle.obs_dim();
  if (tasks) *tasks = static_cast<int>(model->bundle.tasks.size());
  g_last_error.clear();
  return TANDEM_OK;
}

const char* tandem_model_task_label(const tandem_model* model, int i) {
  if (!model || i < 0 || i >= static_cast<int>(model->bundle.tasks.size())) {
    fail(TANDEM_E_INVALID_ARGUMENT, "tandem_model_task_label: no such task");
    return nullptr;
  }
  g_last_error.clear();
  return model->bundle.tasks[static_cast<size_t>(i)].label.c_str();
}

int tandem_model_joints(const tandem_model* model, int* joints, double* period_s) {
  if (!model) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_model_joints: model is NULL");
  if (joints) *joints = model->bundle.joints();
  if (period_s) *period_s = model->bundle.period;
  g_last_error.clear();
  return TANDEM_OK;
}

namespace {
const char* name_at(const tandem_model* model, const std::vector<std::string>* names, int i, const char* who) {
  if (!model || i < 0 || i >= static_cast<int>(names->size())) {
    fail(TANDEM_E_INVALID_ARGUMENT, std::string(who) + ": no such index");
    return nullptr;
  }
  g_last_error.clear();
  return (*names)[static_cast<size_t>(i)].c_str();
}
}  // namespace

const char* tandem_model_state_name(const tandem_model* model, int i) {
  return name_at(model, model ? &model->state_names : nullptr, i, "tandem_model_state_name");
}
const char* tandem_model_obs_name(const tandem_model* model, int i) {
  return name_at(model, model ? &model->bundle.human_dofs : nullptr, i, "tandem_model_obs_name");
}
const char* tandem_model_joint_name(const tandem_model* model, int i) {
  return name_at(model, model ? &model->bundle.robot_dofs : nullptr, i, "tandem_model_joint_name");
}

int tandem_model_filter(const tandem_model* model, const char* task, tandem_filter** out) {
  return guarded([&] {
    if (!out) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_model_filter: out is NULL");
    *out = nullptr;
    if (!model) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_model_filter: model is NULL");
    const tandem::model::TaskModel& t =
        task ? model->bundle.task(task) : model->bundle.tasks.front();
    auto flt = std::make_unique<tandem_filter>(*t.filter);
    flt->tracker.set_gate(t.gate(model->bundle.period));  // tandemd's gate
    flt->tracker.reset(t.initial_mean, t.initial_cov);
    *out = flt.release();
    return static_cast<int>(TANDEM_OK);
  });
}

void tandem_model_destroy(tandem_model* model) { delete model; }

int tandem_model_has_recognizer(const tandem_model* model, int* has) {
  if (!model || !has) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_model_has_recognizer: NULL argument");
  *has = model->recognizer ? 1 : 0;
  g_last_error.clear();
  return TANDEM_OK;
}

namespace {

// tandem_model_recognize's checks of the model's recognizer and the window (its messages): the
// window as an n×F matrix into Y, or the failure's code.
int read_recognizer_window(const tandem_model& model, const double* window, int n, Eigen::MatrixXd& Y) {
  if (!model.recognizer)
    return fail(TANDEM_E_INVALID_ARGUMENT,
                "tandem_model_recognize: the model has no task recognizer (" +
                    std::string(model.bundle.tasks.size() < 2 ? "it has one task" : "trained with --no-recognizer") +
                    ")");
  if (n < 2 || n > 10000000)
    return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_model_recognize: observation window too short or too long: n = " +
                                               std::to_string(n) + " (need 2 <= n <= 10^7)");
  Y = read(window, n, model.recognizer->window().channels);
  for (int k = 0; k < n; ++k)
    if (!Y.row(k).allFinite())
      return fail(TANDEM_E_INVALID_ARGUMENT,
                  "tandem_model_recognize: window row " + std::to_string(k) + " contains NaN or Inf");
  return TANDEM_OK;
}

}  // namespace

int tandem_model_recognize_ex(const tandem_model* model, const double* window, int n,
                              double* probs_out, double* normalised_out, double* progress_out,
                              int* decision) {
  return guarded([&] {
    if (!model || !window || !probs_out || !decision)
      return fail(TANDEM_E_INVALID_ARGUMENT,
                  "tandem_model_recognize: model, window, probs_out and decision must not be NULL");
    Eigen::MatrixXd Y;
    if (const int st = read_recognizer_window(*model, window, n, Y); st != TANDEM_OK) return st;
    const tandem::recognise::TaskRecognizer& r = *model->recognizer;
    const tandem::recognise::RecognizerWorkspace ws = tandem::recognise::recognise_stream(r, Y);
    const int C = r.tasks();
    for (int c = 0; c < C; ++c) probs_out[c] = ws.probability(c);
    if (normalised_out)
      for (int c = 0; c < C; ++c) normalised_out[c] = ws.distribution(c);
    if (progress_out) *progress_out = ws.tracker.progress(r.window());
    *decision = ws.decision;
    return static_cast<int>(TANDEM_OK);
  });
}

int tandem_model_recognize(const tandem_model* model, const double* window, int n,
                           double* probs_out, int* decision) {
  return tandem_model_recognize_ex(model, window, n, probs_out, nullptr, nullptr, decision);
}

int tandem_model_recognize_novelty(const tandem_model* model, const double* window, int n, double period_s,
                                   int* decision, double* novelty_out) {
  return guarded([&] {
    if (!(std::isfinite(period_s) && period_s > 0.0 && period_s <= 60.0))
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_model_recognize_novelty: period_s must be in (0, 60] s");
    if (!model || !window || !decision)
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_model_recognize_novelty: model, window and decision must not be NULL");
    tandem::io::Demonstration demo;  // the window's checks (and messages) are tandem_model_recognize's
    if (const int st = read_recognizer_window(*model, window, n, demo.position); st != TANDEM_OK) return st;
    demo.time = Eigen::VectorXd::LinSpaced(n, 0.0, period_s * static_cast<double>(n - 1));
    const tandem::recognise::NoveltyTrace tr = tandem::recognise::novelty_stream(model->bundle, *model->recognizer, demo);
    *decision = tr.decision(n - 1);
    if (novelty_out)
      for (Eigen::Index c = 0; c < tr.average.cols(); ++c) novelty_out[c] = tr.average(n - 1, c);
    return static_cast<int>(TANDEM_OK);
  });
}

}  // extern "C"
