// The C facade (include/tandem/tandem.h): each entry point validates its arguments, catches
// every exception and turns it into a status code plus a per-thread message.
#include "tandem/tandem.h"

#include <Eigen/Core>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <limits>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include "tandem/core/error.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/filter/moment_matching.hpp"
#include "tandem/filter/tracker.hpp"
#include "tandem/gp/gp_model.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/recognise/model_file.hpp"

struct tandem_gp {
  explicit tandem_gp(tandem::gp::GpModel m)
      : model(std::move(m)), ws(model), mu(model.d()), Sigma(model.d(), model.d()),
        M(model.e()), V(model.e(), model.e()), C(model.d(), model.e()) {}
  tandem::gp::GpModel model;
  tandem::filter::MomentWorkspace ws;
  Eigen::VectorXd mu;  // column-major copies of the caller's row-major arrays
  Eigen::MatrixXd Sigma;
  Eigen::VectorXd M;
  Eigen::MatrixXd V, C;
};

// The filter handle is the daemon's belief holder, filter::Tracker, on its own copy of the model.
struct tandem_filter {
  explicit tandem_filter(tandem::filter::GpAdfModel m)
      : model(std::move(m)), tracker(model), pi(model.obs_dim()), Sigma_pi(model.obs_dim(), model.obs_dim()) {}
  tandem::filter::GpAdfModel model;
  tandem::filter::Tracker tracker;  // after model: it refers to it
  Eigen::VectorXd pi;
  Eigen::MatrixXd Sigma_pi;
};

struct tandem_model {
  tandem::model::Bundle bundle;
  std::shared_ptr<const tandem::recognise::TaskRecognizer> recognizer;  // parsed once at load
  std::vector<std::string> state_names;  // bundle.layout.names(robot_dofs)
};

// The tracker handle: tandemd's filter::Tracker for one task (runtime::ControlLoop's gate and
// start), on the model's clock. Every buffer is sized here, so its calls allocate nothing.
struct tandem_tracker {
  tandem_tracker(const tandem::model::Bundle& b, const tandem::model::TaskModel& t)
      : model(t.filter), label(t.label), m0(t.initial_mean), P0(t.initial_cov), period(b.period),
        joints(b.joints()), nis_scale(t.nis_scale), tracker(*model),
        pi(model->obs_dim()), Sigma_pi(model->obs_dim(), model->obs_dim()), psd(model->obs_dim()),
        mean(joints), sd(joints),
        means(model->state_dim(), TANDEM_PREVIEW_MAX),
        covs(model->state_dim(), static_cast<Eigen::Index>(TANDEM_PREVIEW_MAX) * model->state_dim()) {
    set_gate(tandem::filter::InnovationGate::kDefaultFalseAlarm, tandem::filter::InnovationGate::kDefaultReacquireS);
  }
  // As ControlLoop: the task's calibrated gate, re-acquisition timed by the caller's clock.
  void set_gate(double false_alarm, double reacquire) {
    tandem::filter::InnovationGate g =
        tandem::filter::InnovationGate::for_period(period, false_alarm, reacquire, nis_scale);
    g.reacquire_after = 0;
    tracker.set_gate(g);
    reacquire_s = reacquire;
  }
  std::shared_ptr<const tandem::filter::GpAdfModel> model;
  std::string label;
  Eigen::VectorXd m0;
  Eigen::MatrixXd P0;
  double period;
  int joints;
  double nis_scale;
  double reacquire_s = 0.0;
  tandem::filter::Tracker tracker;  // after model: it refers to it
  bool started = false;
  double t0 = 0.0, last_accepted_t = 0.0;
  tandem_tracker_counts counts{0, 0, 0, 0, 0, 0};
  Eigen::VectorXd pi;
  Eigen::MatrixXd Sigma_pi;
  Eigen::LDLT<Eigen::MatrixXd> psd;  // the PSD check of Sigma_pi, sized once
  Eigen::VectorXd mean, sd;
  Eigen::MatrixXd means, covs;  // preview buffers, TANDEM_PREVIEW_MAX steps
};

struct tandem_recognizer {
  explicit tandem_recognizer(std::shared_ptr<const tandem::recognise::TaskRecognizer> r)
      : model(std::move(r)), ws(*model), y(model->window().channels) {}
  std::shared_ptr<const tandem::recognise::TaskRecognizer> model;
  tandem::recognise::RecognizerWorkspace ws;
  Eigen::VectorXd y;
};

namespace {

thread_local std::string g_last_error;

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

int fail(int code, const std::string& message) {
  g_last_error = message;
  return code;
}

// Runs `body`, mapping every exception to a status (the facade's single catch site).
template <typename F>
int guarded(F&& body) {
  try {
    g_last_error.clear();
    return body();
  } catch (const tandem::Error& e) {
    const std::string m = e.what();
    const bool numerical = m.find("positive definite") != std::string::npos;
    return fail(numerical ? TANDEM_E_NUMERICAL : TANDEM_E_INVALID_ARGUMENT, m);
  } catch (const std::bad_alloc&) {
    return fail(TANDEM_E_INTERNAL, "out of memory");
  } catch (const std::exception& e) {
    return fail(TANDEM_E_INTERNAL, std::string("internal error: ") + e.what());
  } catch (...) {
    return fail(TANDEM_E_INTERNAL, "internal error: unknown exception");
  }
}

Eigen::MatrixXd read(const double* p, int rows, int cols) {
  return Eigen::Map<const RowMajor>(p, rows, cols);
}

// The tracker's observation and its covariance, copied into its buffers and checked: finite,
// Σ_π symmetric and positive semi-definite. "" when valid, else the reason. Allocation-free.
const char* load_observation(tandem_tracker& tr, const double* pi, const double* Sigma_pi) {
  const Eigen::Index F = tr.pi.size();
  tr.pi = Eigen::Map<const Eigen::VectorXd>(pi, F);
  tr.Sigma_pi = Eigen::Map<const RowMajor>(Sigma_pi, F, F);
  if (!tr.pi.allFinite() || !tr.Sigma_pi.allFinite()) return "pi or Sigma_pi contains NaN or Inf";
  const double scale = 1.0 + tr.Sigma_pi.cwiseAbs().maxCoeff();
  for (Eigen::Index r = 0; r < F; ++r)
    for (Eigen::Index c = r + 1; c < F; ++c)
      if (std::abs(tr.Sigma_pi(r, c) - tr.Sigma_pi(c, r)) > 1e-9 * scale) return "Sigma_pi is not symmetric";
  tr.psd.compute(tr.Sigma_pi);
  if (tr.psd.info() != Eigen::Success || tr.psd.vectorD().minCoeff() < -1e-12 * scale)
    return "Sigma_pi is not positive semi-definite";
  return "";
}

// The tracker's step of time t (round((t − t0)/period), or floor), or −1 when t is not a usable
// time: NaN, Inf, more than half a period before t0, or more than TANDEM_MAX_GAP_STEPS after the
// belief's step (one call never predicts across more).
long step_of(const tandem_tracker& tr, double t, bool floor_it) {
  const double x = (t - tr.t0) / tr.period;
  const double last = static_cast<double>(tr.tracker.step() + TANDEM_MAX_GAP_STEPS);
  if (!std::isfinite(x) || x < -0.5 || x > last + 0.5) return -1;
  const long k = std::max(0L, static_cast<long>(floor_it ? std::floor(x + 1e-9) : std::nearbyint(x)));
  return k > tr.tracker.step() + TANDEM_MAX_GAP_STEPS ? -1 : k;
}

void write_info(tandem_step_info* info, int status, int code, const tandem_tracker& tr) {
  if (!info) return;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  *info = tandem_step_info{status, code, tr.tracker.step(), tr.tracker.predicted() ? 1 : 0, 0, 0, nan, nan,
                           tr.tracker.threshold_for(tr.tracker.step() + 1), 1.0, 0.0};
}

// After Tracker::observe/update of the observation of time t: counts, the re-acquisition clock,
// the info, and the status.
int finish_step(tandem_tracker& tr, const tandem::filter::StepResult& r, double t, double threshold,
                tandem_step_info* info, const char* who) {
  using tandem::filter::StepCode;
  tr.counts.reacquisitions = tr.tracker.reacquisitions();
  int status = TANDEM_OK;
  if (r.ok()) {
    ++tr.counts.updates;
    tr.last_accepted_t = t;
  } else if (r.code == StepCode::gated) {
    ++tr.counts.gated;
    status = TANDEM_GATED;
  } else {
    ++tr.counts.failures;
    status = TANDEM_E_NUMERICAL;
  }
  write_info(info, status, static_cast<int>(r.code), tr);
  if (info) {
    info->out_of_support = r.out_of_support ? 1 : 0;
    info->log_likelihood = r.log_likelihood;
    info->nis = r.nis;
    info->gate_threshold = threshold;
    info->inflation = r.inflation;
    info->jitter = r.jitter;
  }
  if (status == TANDEM_E_NUMERICAL)
    return fail(TANDEM_E_NUMERICAL, std::string(who) + ": step failed (code " + std::to_string(static_cast<int>(r.code)) +
                                        "); the belief is kept");
  return status;
}

// Predictions up to step k (none when it is not ahead), counted; a failure counted too.
tandem::filter::MomentStatus predict_counted(tandem_tracker& tr, long k) {
  const long before = tr.tracker.step();
  const tandem::filter::MomentStatus st = tr.tracker.predict_to(k);
  tr.counts.predictions += tr.tracker.step() - before;
  if (!st.ok()) ++tr.counts.failures;
  return st;
}

// The first observation: the belief starts at the task's prior, at step 0 and time t.
int start(tandem_tracker& tr, double t, tandem_step_info* info) {
  tr.tracker.reset(tr.m0, tr.P0, 0);
  tr.started = true;
  tr.t0 = tr.last_accepted_t = t;
  write_info(info, TANDEM_OK, 0, tr);
  if (info) info->started = 1;
  return TANDEM_OK;
}

}  // namespace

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
    const tandem::filter::InnovationGate g{false_alarm, reacquire_steps, flt->tracker.gate().nis_scale};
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

int tandem_model_recognize_ex(const tandem_model* model, const double* window, int n,
                              double* probs_out, double* normalised_out, double* progress_out,
                              int* decision) {
  return guarded([&] {
    if (!model || !window || !probs_out || !decision)
      return fail(TANDEM_E_INVALID_ARGUMENT,
                  "tandem_model_recognize: model, window, probs_out and decision must not be NULL");
    if (!model->recognizer)
      return fail(TANDEM_E_INVALID_ARGUMENT,
                  "tandem_model_recognize: the model has no task recognizer (" +
                      std::string(model->bundle.tasks.size() < 2 ? "it has one task"
                                                                 : "trained with --no-recognizer") +
                      ")");
    if (n < 2 || n > 10000000)
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_model_recognize: observation window too short or too long: n = " +
                                                 std::to_string(n) + " (need 2 <= n <= 10^7)");
    const tandem::recognise::TaskRecognizer& r = *model->recognizer;
    const int F = r.window().channels;
    const Eigen::MatrixXd Y = read(window, n, F);
    for (int k = 0; k < n; ++k)
      if (!Y.row(k).allFinite())
        return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_model_recognize: window row " + std::to_string(k) +
                                                   " contains NaN or Inf");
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

int tandem_tracker_create(const tandem_model* model, const char* task, tandem_tracker** out) {
  return guarded([&] {
    if (!out) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_create: out is NULL");
    *out = nullptr;
    if (!model) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_create: model is NULL");
    const tandem::model::TaskModel& t = task ? model->bundle.task(task) : model->bundle.tasks.front();
    auto tr = std::make_unique<tandem_tracker>(model->bundle, t);
    *out = tr.release();
    return static_cast<int>(TANDEM_OK);
  });
}

void tandem_tracker_destroy(tandem_tracker* tr) { delete tr; }

int tandem_tracker_dims(const tandem_tracker* tr, int* state_dim, int* obs_dim, int* joints, double* period_s) {
  if (!tr) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_dims: tracker is NULL");
  if (state_dim) *state_dim = tr->model->state_dim();
  if (obs_dim) *obs_dim = tr->model->obs_dim();
  if (joints) *joints = tr->joints;
  if (period_s) *period_s = tr->period;
  g_last_error.clear();
  return TANDEM_OK;
}

const char* tandem_tracker_task(const tandem_tracker* tr) {
  if (!tr) {
    fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_task: tracker is NULL");
    return nullptr;
  }
  g_last_error.clear();
  return tr->label.c_str();
}

int tandem_tracker_restart(tandem_tracker* tr) {
  if (!tr) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_restart: tracker is NULL");
  tr->started = false;
  g_last_error.clear();
  return TANDEM_OK;
}

int tandem_tracker_observe(tandem_tracker* tr, double t, const double* pi, const double* Sigma_pi,
                           tandem_step_info* info) {
  return guarded([&] {
    if (!tr || !pi || !Sigma_pi) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_observe: NULL argument");
    if (!std::isfinite(t)) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_observe: t is NaN or Inf");
    const long k = tr->started ? step_of(*tr, t, false) : 0;
    if (k < 0)
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_observe: t is more than half a period before the tracker's start, or more than "
                  "TANDEM_MAX_GAP_STEPS steps after its belief (restart the tracker)");
    if (const char* why = load_observation(*tr, pi, Sigma_pi); *why)
      return fail(TANDEM_E_INVALID_ARGUMENT, std::string("tandem_tracker_observe: ") + why);
    if (!tr->started) return start(*tr, t, info);
    if (!tr->tracker.can_observe(k)) {
      ++tr->counts.stale;
      write_info(info, TANDEM_STALE, static_cast<int>(tandem::filter::StepCode::stale_step), *tr);
      return static_cast<int>(TANDEM_STALE);
    }
    // Re-acquisition on the caller's clock, as tandemd (ControlLoop::filter_step).
    if (tr->reacquire_s > 0.0 && t - tr->last_accepted_t > tr->reacquire_s + 1e-9) tr->tracker.open_gate();
    const long before = tr->tracker.step();
    const double threshold = tr->tracker.threshold_for(k);
    const tandem::filter::StepResult r = tr->tracker.observe(k, tr->pi, tr->Sigma_pi);
    tr->counts.predictions += std::max(0L, tr->tracker.step() - before - 1);
    return finish_step(*tr, r, t, threshold, info, "tandem_tracker_observe");
  });
}

int tandem_tracker_predict(tandem_tracker* tr, double t, tandem_step_info* info) {
  return guarded([&] {
    if (!tr) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_predict: tracker is NULL");
    if (!tr->started) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_predict: no belief yet (no observation)");
    const long k = step_of(*tr, t, false);
    if (k < 0) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_predict: t is NaN, Inf, before the start or more than "
                  "TANDEM_MAX_GAP_STEPS steps after the belief");
    if (!predict_counted(*tr, k).ok()) {
      write_info(info, TANDEM_E_NUMERICAL, static_cast<int>(tandem::filter::StepCode::predict_failed), *tr);
      return fail(TANDEM_E_NUMERICAL, "tandem_tracker_predict: the prediction failed at step " +
                                          std::to_string(tr->tracker.step() + 1) + "; the belief is kept there");
    }
    write_info(info, TANDEM_OK, 0, *tr);
    return static_cast<int>(TANDEM_OK);
  });
}

int tandem_tracker_prepare(tandem_tracker* tr) {
  return guarded([&] {
    if (!tr) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_prepare: tracker is NULL");
    if (!tr->started) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_prepare: no belief yet (no observation)");
    if (!tr->tracker.prepare().ok())
      return fail(TANDEM_E_NUMERICAL, "tandem_tracker_prepare: the prediction failed; the belief is kept");
    return static_cast<int>(TANDEM_OK);
  });
}

int tandem_tracker_update(tandem_tracker* tr, const double* pi, const double* Sigma_pi, tandem_step_info* info) {
  return guarded([&] {
    if (!tr || !pi || !Sigma_pi) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_update: NULL argument");
    if (const char* why = load_observation(*tr, pi, Sigma_pi); *why)
      return fail(TANDEM_E_INVALID_ARGUMENT, std::string("tandem_tracker_update: ") + why);
    if (!tr->started) return start(*tr, 0.0, info);
    const long k = tr->tracker.step() + 1;
    const double t = tr->t0 + static_cast<double>(k) * tr->period;
    if (tr->reacquire_s > 0.0 && t - tr->last_accepted_t > tr->reacquire_s + 1e-9) tr->tracker.open_gate();
    const double threshold = tr->tracker.threshold_for(k);
    const tandem::filter::StepResult r = tr->tracker.update(tr->pi, tr->Sigma_pi);
    return finish_step(*tr, r, t, threshold, info, "tandem_tracker_update");
  });
}

int tandem_tracker_command(tandem_tracker* tr, double t, double* mean, double* sd) {
  return guarded([&] {
    if (!tr || !mean || !sd) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_command: NULL argument");
    if (!tr->started) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_command: no belief yet (no observation)");
    const long k = step_of(*tr, t, true);
    if (k < 0) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_command: t is NaN, Inf, before the start or more than "
                  "TANDEM_MAX_GAP_STEPS steps after the belief");
    if (!predict_counted(*tr, k).ok())
      return fail(TANDEM_E_NUMERICAL, "tandem_tracker_command: the prediction to t failed; the belief is kept");
    const double alpha = (t - tr->t0) / tr->period - static_cast<double>(tr->tracker.step());
    tr->tracker.hold(alpha > 1e-9 ? alpha : 0.0, tr->mean);
    const Eigen::Index J = tr->joints;
    tr->sd = tr->tracker.cov().diagonal().head(J).cwiseMax(0.0).cwiseSqrt();
    Eigen::Map<Eigen::VectorXd>(mean, J) = tr->mean;
    Eigen::Map<Eigen::VectorXd>(sd, J) = tr->sd;
    return static_cast<int>(TANDEM_OK);
  });
}

int tandem_tracker_preview(tandem_tracker* tr, int k, double* mean, double* sd) {
  return guarded([&] {
    if (!tr || !mean || !sd) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_preview: NULL argument");
    if (k < 1 || k > TANDEM_PREVIEW_MAX)
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_preview: k = " + std::to_string(k) +
                                                 " outside [1, " + std::to_string(TANDEM_PREVIEW_MAX) + "]");
    if (!tr->started) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_preview: no belief yet (no observation)");
    const Eigen::Index D = tr->model->state_dim(), J = tr->joints;
    const tandem::filter::LookaheadResult r = tr->tracker.preview(tr->means.leftCols(k), tr->covs.leftCols(k * D));
    if (!r.ok())
      return fail(TANDEM_E_NUMERICAL, "tandem_tracker_preview: the prediction failed " + std::to_string(r.steps + 1) +
                                          " steps ahead");
    for (int j = 0; j < k; ++j)
      for (Eigen::Index i = 0; i < J; ++i) {
        mean[j * J + i] = tr->means(i, j);
        sd[j * J + i] = std::sqrt(std::max(0.0, tr->covs(i, j * D + i)));
      }
    return static_cast<int>(TANDEM_OK);
  });
}

int tandem_tracker_belief(const tandem_tracker* tr, long* step, double* t, int* predicted, double* m, double* P) {
  if (!tr) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_belief: tracker is NULL");
  if (!tr->started) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_belief: no belief yet (no observation)");
  const Eigen::Index D = tr->model->state_dim();
  if (step) *step = tr->tracker.step();
  if (t) *t = tr->t0 + static_cast<double>(tr->tracker.step()) * tr->period;
  if (predicted) *predicted = tr->tracker.predicted() ? 1 : 0;
  if (m) Eigen::Map<Eigen::VectorXd>(m, D) = tr->tracker.mean();
  if (P) Eigen::Map<RowMajor>(P, D, D) = tr->tracker.cov();
  g_last_error.clear();
  return TANDEM_OK;
}

int tandem_tracker_set_gate(tandem_tracker* tr, double false_alarm, double reacquire_s) {
  return guarded([&] {
    if (!tr) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_set_gate: tracker is NULL");
    if (!(false_alarm >= 0.0 && false_alarm <= 0.5) || !(reacquire_s >= 0.0 && reacquire_s <= 3600.0))
      return fail(TANDEM_E_INVALID_ARGUMENT,
                  "tandem_tracker_set_gate: need false_alarm in [0, 0.5] and reacquire_s in [0, 3600]");
    tr->set_gate(false_alarm, reacquire_s);
    return static_cast<int>(TANDEM_OK);
  });
}

int tandem_tracker_counts_get(const tandem_tracker* tr, tandem_tracker_counts* out) {
  if (!tr || !out) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_counts_get: NULL argument");
  *out = tr->counts;
  g_last_error.clear();
  return TANDEM_OK;
}

int tandem_recognizer_create(const tandem_model* model, tandem_recognizer** out) {
  return guarded([&] {
    if (!out) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_recognizer_create: out is NULL");
    *out = nullptr;
    if (!model) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_recognizer_create: model is NULL");
    if (!model->recognizer)
      return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_recognizer_create: the model has no task recognizer");
    auto r = std::make_unique<tandem_recognizer>(model->recognizer);
    *out = r.release();
    return static_cast<int>(TANDEM_OK);
  });
}

void tandem_recognizer_destroy(tandem_recognizer* rec) { delete rec; }

int tandem_recognizer_reset(tandem_recognizer* rec) {
  if (!rec) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_recognizer_reset: recognizer is NULL");
  rec->ws.reset();
  g_last_error.clear();
  return TANDEM_OK;
}

int tandem_recognizer_observe(tandem_recognizer* rec, const double* pi, double* probs_out, double* progress_out,
                              int* decision) {
  return guarded([&] {
    if (!rec || !pi) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_recognizer_observe: NULL argument");
    rec->y = Eigen::Map<const Eigen::VectorXd>(pi, rec->y.size());
    if (!rec->y.allFinite()) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_recognizer_observe: pi contains NaN or Inf");
    const tandem::recognise::ObserveResult r = tandem::recognise::observe(*rec->model, rec->ws, rec->y);
    if (!r.ok()) return fail(TANDEM_E_INVALID_ARGUMENT, std::string("tandem_recognizer_observe: ") + tandem::recognise::describe(r.code));
    if (probs_out)
      for (int c = 0; c < rec->model->tasks(); ++c) probs_out[c] = rec->ws.probability(c);
    if (progress_out) *progress_out = r.progress;
    if (decision) *decision = r.decision;
    return static_cast<int>(TANDEM_OK);
  });
}

}  // extern "C"
