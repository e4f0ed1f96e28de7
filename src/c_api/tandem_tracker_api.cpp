// The C facade's tracker (tandemd's filter::Tracker on the model's clock) and online recognizer
// entry points (include/tandem/tandem.h), on the handles and the catch site of c_api_handles.hpp.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "c_api_handles.hpp"

using tandem::c_api::fail;
using tandem::c_api::g_last_error;
using tandem::c_api::guarded;
using tandem::c_api::RowMajor;

namespace {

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

// Re-acquisition on the caller's clock, as tandemd's (ControlLoop::filter_step): no observation
// accepted for longer than reacquire_s before the one of time t opens the gate.
void open_gate_if_due(tandem_tracker& tr, double t) {
  tr.tracker.open_gate_if_quiet(t - tr.last_accepted_t, tr.reacquire_s);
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
    open_gate_if_due(*tr, t);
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
    open_gate_if_due(*tr, t);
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

int tandem_tracker_modes(const tandem_tracker* tr, int* count, double* p, int capacity) {
  if (!tr || !count) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_modes: NULL argument");
  if (p && capacity < 0) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_modes: capacity must be >= 0");
  const Eigen::VectorXd& mu = tr->tracker.mode_probabilities();
  *count = static_cast<int>(mu.size());
  if (p)
    for (Eigen::Index j = 0; j < mu.size() && j < capacity; ++j) p[j] = mu(j);
  g_last_error.clear();
  return TANDEM_OK;
}

int tandem_tracker_set_gate(tandem_tracker* tr, double false_alarm, double reacquire_s) {
  return guarded([&] {
    if (!tr) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_set_gate: tracker is NULL");
    try {  // the gate's own checks (InnovationGate::for_period); a refused gate changes nothing
      tr->set_gate(false_alarm, reacquire_s);
    } catch (const tandem::Error& e) {
      return fail(TANDEM_E_INVALID_ARGUMENT, std::string("tandem_tracker_set_gate: ") + e.what());
    }
    return static_cast<int>(TANDEM_OK);
  });
}

int tandem_tracker_counts_get(const tandem_tracker* tr, tandem_tracker_counts* out) {
  if (!tr || !out) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_counts_get: NULL argument");
  *out = tr->counts;
  g_last_error.clear();
  return TANDEM_OK;
}

int tandem_tracker_gate_counts(const tandem_tracker* tr, long* jumps, long* slips) {
  if (!tr) return fail(TANDEM_E_INVALID_ARGUMENT, "tandem_tracker_gate_counts: tracker is NULL");
  if (jumps) *jumps = tr->tracker.jumps();
  if (slips) *slips = tr->tracker.slips();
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
