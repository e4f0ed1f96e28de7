#include "tandem/recognise/novelty_monitor.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "tandem/core/chi_square.hpp"
#include "tandem/core/error.hpp"

namespace tandem::recognise {

std::string NoveltyOptions::validate() const {
  if (!(quantile > 0.0 && quantile < 0.5)) return "novelty quantile must be in (0, 0.5)";
  if (!(time_constant_s > 0.0 && std::isfinite(time_constant_s))) return "novelty time constant must be > 0";
  if (!(margin_sds >= 0.0 && margin_sds <= 10.0)) return "novelty margin must be in [0, 10] standard deviations";
  return "";
}

NoveltyMonitor::NoveltyMonitor(const model::Bundle& bundle, NoveltyOptions options)
    : bundle_(bundle), opt_(options) {
  const std::string why = opt_.validate();
  require(why.empty(), "novelty monitor: " + why);
  require(!bundle.tasks.empty(), "novelty monitor: the model has no tasks");
  threshold_ = chi_square_quantile_upper(opt_.quantile, bundle.obs_dim());
  for (const auto& t : bundle.tasks)
    trackers_.push_back(std::make_unique<filter::Tracker>(*t.filter, 1, t.gate(bundle.period)));
  const auto C = static_cast<Eigen::Index>(trackers_.size());
  average_ = margin_ = Eigen::VectorXd::Zero(C);
  variance_.resize(C);
  rho_.resize(C);
  for (Eigen::Index c = 0; c < C; ++c) {  // measured at training, else independent χ²_F samples
    const model::TaskModel& t = bundle.tasks[static_cast<size_t>(c)];
    const bool measured = t.novelty_variance > 0.0;
    variance_(c) = measured ? t.novelty_variance : 2.0 * bundle.obs_dim();
    rho_(c) = measured ? t.novelty_autocorrelation : 0.0;
  }
  reset();
}

void NoveltyMonitor::reset() {
  for (size_t c = 0; c < trackers_.size(); ++c)
    trackers_[c]->reset(bundle_.tasks[c].initial_mean, bundle_.tasks[c].initial_cov, 0);
  average_.setZero();
  margin_.setZero();
  started_ = any_ = false;
}

bool NoveltyMonitor::observe(double t_s, const Eigen::Ref<const Eigen::VectorXd>& y,
                             const Eigen::Ref<const Eigen::MatrixXd>& Sigma) {
  const int F = bundle_.obs_dim();
  if (y.size() != F || Sigma.rows() != F || Sigma.cols() != F)
    throw Error("novelty monitor: observation must have " + std::to_string(F) + " entries and its covariance " +
                std::to_string(F) + "x" + std::to_string(F));
  if (!std::isfinite(t_s) || !y.allFinite() || !Sigma.allFinite()) return false;
  if (!started_) {  // the filters' prior is at the stream's first observation
    started_ = true;
    t0_ = last_t_ = t_s;
    return true;
  }
  const long k = std::lround((t_s - t0_) / bundle_.period);
  if (k < 1 || !trackers_.front()->can_observe(k)) return false;
  const double dt = std::max(0.0, t_s - last_t_);
  const double w = any_ ? 1.0 - std::exp(-dt / opt_.time_constant_s) : 1.0;
  for (size_t c = 0; c < trackers_.size(); ++c) {
    const filter::StepResult r = trackers_[c]->observe(k, y, Sigma);
    const double scale = bundle_.tasks[c].nis_scale;
    // A step whose S could not be factored explains nothing: it counts at the cap.
    const double v = std::isfinite(r.nis) ? std::min(r.nis / scale, 2.0 * threshold_) : 2.0 * threshold_;
    const auto i = static_cast<Eigen::Index>(c);
    average_(i) += w * (v - average_(i));
    margin_(i) = novelty_margin(variance_(i), rho_(i) > 0.0 ? std::pow(rho_(i), dt / bundle_.period) : 0.0, w);
  }
  any_ = true;
  last_t_ = t_s;
  return true;
}

NoveltyTrace novelty_stream(const model::Bundle& bundle, const TaskRecognizer& recognizer, const io::Demonstration& demo,
                            const NoveltyOptions& options) {
  const int F = bundle.obs_dim();
  require(demo.n_dof() == F && recognizer.window().channels == F,
          "novelty: the stream has " + std::to_string(demo.n_dof()) + " channels, the model observes " +
              std::to_string(F));
  NoveltyTrace tr;
  check_stream(recognizer, demo.position);
  NoveltyMonitor mon(bundle, options);
  RecognizerWorkspace ws(recognizer);
  tr.threshold = mon.threshold();
  const Eigen::Index T = demo.position.rows();
  tr.eta.resize(T, recognizer.tasks());
  tr.classifier.resize(T);
  tr.average.resize(T, mon.tasks());
  tr.margin.resize(T, mon.tasks());
  tr.decision.resize(T);
  const Eigen::MatrixXd zero = Eigen::MatrixXd::Zero(F, F);
  for (Eigen::Index k = 0; k < T; ++k) {
    const Eigen::VectorXd y = demo.position.row(k).transpose();
    tr.classifier(k) = observe(recognizer, ws, y).decision;
    tr.eta.row(k) = ws.probability.transpose();
    const int outcome = k > 0 ? tr.decision(k - 1) : kUnknownTask;
    if (novelty_observes(outcome, ws)) mon.observe(demo.time(k), y, zero);  // as tandemd: see TaskSwitchingLoop
    for (int c = 0; c < mon.tasks(); ++c) {
      tr.average(k, c) = mon.average(c);
      tr.margin(k, c) = mon.margin(c);
    }
    tr.decision(k) = mon.veto(tr.classifier(k), outcome);
  }
  return tr;
}

}  // namespace tandem::recognise
