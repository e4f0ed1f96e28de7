#pragma once
// What the C facade's translation units share (src/c_api/): the handles behind the opaque types
// of include/tandem/tandem.h, the per-thread last-error message, and the single catch site that
// turns every exception into a status. tandem_c_api.cpp has the GP, filter and model entry
// points; tandem_tracker_api.cpp the tracker's and the online recognizer's.
#include <Eigen/Cholesky>
#include <Eigen/Core>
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
#include "tandem/tandem.h"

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
    tracker.set_gate(tandem::filter::InnovationGate::on_caller_clock(period, false_alarm, reacquire, nis_scale));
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

namespace tandem::c_api {

// The last failure's message, per thread (tandem_last_error()).
inline thread_local std::string g_last_error;

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

inline int fail(int code, const std::string& message) {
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

inline Eigen::MatrixXd read(const double* p, int rows, int cols) {
  return Eigen::Map<const RowMajor>(p, rows, cols);
}

}  // namespace tandem::c_api
