// Training a task model from grid sequences (fit_task) and a whole model file from a training
// manifest (train_task, train_bundle). The encoding of the demonstrations:
// demonstration_encoding.cpp; f's and h's training sets: training_sets.cpp; the noise
// calibration: noise_calibration.cpp.
#include "tandem/model/training.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <memory>

#include "tandem/core/error.hpp"
#include "tandem/filter/gp_adf.hpp"
#include "tandem/model/cost_calibration.hpp"
#include "training_internal.hpp"

namespace tandem::model {
using detail::Calibration, detail::calibrate_inflation, detail::constant_targets, detail::calibrate_noise, detail::initial_belief,
    detail::report, detail::rows_of, detail::OutputSpec, detail::OutputSpecs, detail::output_specs, detail::Pools,
    detail::build_pools, detail::select_points;

namespace {

gp::GpModel train_outputs(const Eigen::MatrixXd& X, const Eigen::MatrixXd& Y, const TrainOptions& o,
                          const std::vector<OutputSpec>& spec, std::vector<double>& nlml,
                          const Progress& progress, double f0, double f1, const std::string& what) {
  const Eigen::Index E = Y.cols();
  gp::GpHyper h{Eigen::MatrixXd(E, X.cols()), Eigen::VectorXd(E), Eigen::VectorXd(E)};
  Eigen::VectorXd mean(E);
  Eigen::MatrixXd Yt = Y;  // constant columns made exactly constant below
  nlml.assign(static_cast<size_t>(E), 0.0);
  // The outputs trained by evidence maximisation, in groups: one output each, or with
  // TrainOptions::shared_length_scales every output of the same spec in one group with one ℓ.
  std::vector<std::vector<Eigen::Index>> groups;
  for (Eigen::Index a = 0; a < E; ++a) {
    const double ymean = Y.col(a).mean();
    if (constant_targets(Y.col(a))) {
      // Constant targets (a joint that never moves): nothing to learn, and the evidence has
      // no optimum (it grows without bound as α, σ_n → 0). Fixed tiny scales instead.
      // The prior mean is the constant itself, so that the centred targets are zero and β = 0:
      // a tiny α with non-zero centred targets would make β ~ y/α² and the moments' variance
      // a cancellation of huge terms (a phase advance Δs = ρ constant over all demonstrations
      // did exactly that).
      const double m = ymean;
      for (Eigen::Index d = 0; d < X.cols(); ++d) {
        const double sd = std::sqrt((X.col(d).array() - X.col(d).mean()).square().mean());
        h.log_ell(a, d) = std::log(sd > 1e-12 ? sd : 1.0);
      }
      h.log_sf(a) = std::log(1e-6 * (1.0 + std::abs(ymean)));
      h.log_sn(a) = h.log_sf(a) - std::log(10.0);
      mean(a) = m;
      // Exactly m: the mean of equal doubles need not equal them, and targets within 1e-12 of
      // it would leave a β of ~1e-4 that makes the output moment-matched (not static) in the
      // filter, at the cost of a moving one and against the step cost estimate.
      Yt.col(a).setConstant(m);
      const Eigen::VectorXd yc = Y.col(a).array() - m;
      nlml[static_cast<size_t>(a)] = gp::se_ard_nlml(X, yc, h.log_ell.row(a).transpose(), h.log_sf(a), h.log_sn(a), nullptr);
      continue;
    }
    const OutputSpec& sa = spec[static_cast<size_t>(a)];
    auto same = [&](const std::vector<Eigen::Index>& g) {
      const OutputSpec& sb = spec[static_cast<size_t>(g.front())];
      return sa.constant_mean == sb.constant_mean && sa.ignored_inputs == sb.ignored_inputs && sa.ell_floor == sb.ell_floor;
    };
    auto it = o.shared_length_scales ? std::find_if(groups.begin(), groups.end(), same) : groups.end();
    if (it == groups.end()) groups.push_back({a}); else it->push_back(a);
  }
  for (size_t gi = 0; gi < groups.size(); ++gi) {
    const std::vector<Eigen::Index>& g = groups[gi];
    report(progress, f0 + (f1 - f0) * double(gi) / double(groups.size()),
           what + (g.size() == 1 ? " output " + std::to_string(g[0] + 1) : " outputs (shared length-scales)") + " of " +
               std::to_string(E));
    gp::GpTrainReport rep;
    gp::GpTrainOptions go = o.gp;
    const OutputSpec& sg = spec[static_cast<size_t>(g[0])];
    go.constant_mean = sg.constant_mean;
    go.ignored_inputs = sg.ignored_inputs;
    go.ell_floor = sg.ell_floor;
    go.shared_length_scales = g.size() > 1;
    Eigen::MatrixXd Yg(Y.rows(), static_cast<Eigen::Index>(g.size()));
    for (size_t k = 0; k < g.size(); ++k) Yg.col(static_cast<Eigen::Index>(k)) = Y.col(g[k]);
    const gp::GpModel one = gp::train_gp(X, Yg, go, &rep);
    for (size_t k = 0; k < g.size(); ++k) {
      const auto kk = static_cast<Eigen::Index>(k);
      h.log_ell.row(g[k]) = one.hyper().log_ell.row(kk);
      h.log_sf(g[k]) = one.hyper().log_sf(kk);
      h.log_sn(g[k]) = one.hyper().log_sn(kk);
      mean(g[k]) = one.mean()(kk);
      nlml[static_cast<size_t>(g[k])] = rep.nlml.at(k);
    }
  }
  if (o.shared_length_scales && groups.size() == 1)  // the constant outputs too: one geometry for the GP
    for (Eigen::Index a = 0; a < E; ++a) h.log_ell.row(a) = h.log_ell.row(groups[0][0]);
  return gp::GpModel(X, std::move(Yt), std::move(h), std::move(mean));
}

// The pool's targets for a FITC model of g's points (TrainOptions::sparse): an output g found
// static (constant targets, β = 0: train_outputs) stays static, its pool targets set to its prior
// mean exactly, so that FITC's β is exactly zero too.
Eigen::MatrixXd pool_targets(const gp::GpModel& g, Eigen::MatrixXd Y) {
  for (int a = 0; a < g.e(); ++a)
    if (g.beta().col(a).cwiseAbs().maxCoeff() == 0.0) Y.col(a).setConstant(g.mean()(a));
  return Y;
}

// White recording noise on top of the calibrated noise (TrainOptions::recording_noise): the mean
// square of recorded − smoothed over every grid point of every demonstration, added to h's
// outputs and to f's first Dq (joint) outputs.
void add_recording_noise(const GridSequences& seq, Eigen::Index Dq, gp::GpHyper& hf, gp::GpHyper& hh) {
  const Eigen::Index F = seq.obs[0].cols(), J = seq.raw_joints[0].cols();
  Eigen::VectorXd vh = Eigen::VectorXd::Zero(F), vq = Eigen::VectorXd::Zero(J);
  double n = 0;
  for (size_t r = 0; r < seq.state.size(); ++r) {
    vh += (seq.raw_obs[r] - seq.obs[r]).colwise().squaredNorm().transpose();
    vq += (seq.raw_joints[r] - seq.state[r].leftCols(J)).colwise().squaredNorm().transpose();
    n += double(seq.obs[r].rows());
  }
  for (Eigen::Index c = 0; c < F; ++c) hh.log_sn(c) = 0.5 * std::log(std::exp(2.0 * hh.log_sn(c)) + vh(c) / n);
  for (Eigen::Index q = 0; q < J && q < Dq; ++q) hf.log_sn(q) = 0.5 * std::log(std::exp(2.0 * hf.log_sn(q)) + vq(q) / n);
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace

namespace detail {

Eigen::MatrixXd rows_of(const Eigen::MatrixXd& A, const std::vector<int>& idx) {
  Eigen::MatrixXd B(static_cast<Eigen::Index>(idx.size()), A.cols());
  for (size_t i = 0; i < idx.size(); ++i) B.row(static_cast<Eigen::Index>(i)) = A.row(idx[i]);
  return B;
}

// m_0, P_0 from the demonstrations' first states (rows of `first`): their mean and covariance
// + ε I; the rate's variance widened to the configured speed range (TrainOptions::rate_range_*)
// and its correlations dropped.
void initial_belief(const Eigen::MatrixXd& first, const TrainOptions& options, const StateLayout& layout,
                    Eigen::VectorXd& m0, Eigen::MatrixXd& P0) {
  const int i_rate = layout.rate_index();
  m0 = first.colwise().mean().transpose();
  const Eigen::MatrixXd c = first.rowwise() - m0.transpose();
  P0 = c.transpose() * c / std::max<double>(1.0, double(first.rows() - 1));
  P0 = 0.5 * (P0 + P0.transpose()).eval();
  const double floor = std::max(1e-10, options.initial_cov_floor * std::max(1e-12, P0.diagonal().mean()));
  P0.diagonal().array() += floor;
  if (i_rate >= 0 && options.rate_range_hi > options.rate_range_lo) {
    const double sd = (options.rate_range_hi - options.rate_range_lo) * m0(i_rate) / 4.0;
    const double v = std::max(P0(i_rate, i_rate), sd * sd);
    P0.row(i_rate).setZero();
    P0.col(i_rate).setZero();
    P0(i_rate, i_rate) = v;
  }
}

}  // namespace detail

TaskModel fit_task(const std::string& label, const GridSequences& seq, const TrainOptions& options,
                   const Progress& progress) {
  require(options.validate().empty(), "training options: " + options.validate());
  require(options.style != kStyleAuto, "training: resolve --style auto (auto_style_dims) before fitting");
  require(seq.state.size() == seq.obs.size() && seq.state.size() >= 2, "training: need >= 2 sequences");
  const Eigen::Index D = seq.state[0].cols(), F = seq.obs[0].cols();
  Eigen::Index nf = 0, nh = 0;
  for (size_t r = 0; r < seq.state.size(); ++r) {
    require(seq.state[r].cols() == D && seq.obs[r].cols() == F && seq.state[r].rows() == seq.obs[r].rows() &&
                seq.state[r].rows() >= 2,
            "training: inconsistent grid sequences");
    nf += seq.state[r].rows() - 1;
    nh += seq.state[r].rows();
  }
  // State layout: [joints (and velocities) | phase | phase rate | style]. Per output of f: the
  // joints follow `absolute_targets`; the phase, its rate and the style are integrated (delta).
  const StateLayout& L = seq.layout;
  require(L.validate().empty() && L.dim() == D && L == options.layout(L.joints, static_cast<int>(seq.state.size())),
          "training: the grid sequences do not match the state options");
  const Eigen::Index Dq = L.joint_dims(), i_phase = L.phase_index(), i_rate = L.rate_index();
  std::vector<filter::Targets> targets(static_cast<size_t>(D), filter::Targets::delta);
  const bool styled = L.style_range().second > 0;
  for (Eigen::Index d = 0; d < Dq; ++d)
    if (options.absolute_targets || styled) targets[static_cast<size_t>(d)] = filter::Targets::absolute;
  const bool advance = i_phase >= 0 && i_rate >= 0 && options.exact_phase_advance;  // ρ right after s
  if (advance) targets[static_cast<size_t>(i_phase)] = filter::Targets::advance;
  const bool adv_in = advance && options.joints_at_advanced_phase;
  const OutputSpecs spec = output_specs(L, options, targets, F);
  const std::vector<OutputSpec>&fspec = spec.f, &hspec = spec.h;
  const Pools pools = build_pools(seq, targets, advance, adv_in, L, nf, nh);
  const Eigen::MatrixXd &Xf = pools.Xf, &Yf = pools.Yf, &Xh = pools.Xh, &Yh = pools.Yh, &first = pools.first;
  const std::vector<int>&group_f = pools.group_f, &group_h = pools.group_h;
  // Outputs of f with constant targets are static (no moment matching, GpAdfModel): with a
  // style state the rate and style increments always, the phase advance when every
  // demonstration has the same rate.
  int moving = 0;
  for (Eigen::Index d = 0; d < D; ++d) moving += !constant_targets(Yf.col(d));
  const double rbar = i_rate >= 0 ? Xf.col(i_rate).mean() : 0.0;  // ρ̄, the pool's mean rate (phase per step)
  TaskModel t;
  // With rate modes each step runs one filter per mode: each gets its share of the budget.
  const int modes = options.rate_modes_walk > 0 && i_rate >= 0 ? 2 : 1;
  StepCostModel cost = options.cost;
  if (options.measure_cost) {
    report(progress, 0.0, "time the step on this machine");
    const StepShape shape{Xf, Yf, Xh, Yh, targets, adv_in, options.progressive, options.shared_length_scales};
    const CostCalibration c = calibrate_step_cost(options.cost, shape, options.budget_us / modes, options.max_points,
                                                  options.min_points, std::max(1, moving));
    cost = c.cost;
    t.cost_measured = true;
    t.step_cost = c.cost;
    t.cost_samples = c.samples;
  }
  const PointBudget pb = points_for_budget(cost, options.budget_us / modes, int(D), int(F), int(nf), int(nh), options.max_points,
                                           options.min_points, std::max(1, moving), options.shared_length_scales);
  t.label = label;
  t.demonstrations = static_cast<int>(seq.state.size());
  t.mean_duration = seq.mean_duration;
  t.human_gpmp = seq.human_gpmp;
  t.robot_gpmp = seq.robot_gpmp;
  t.estimated_step_us = modes * pb.estimated_step_us;
  t.style_variance_kept = seq.style_variance_kept;

  report(progress, 0.0, "select points");
  // f: cover the joint input-target space, so that an ambiguous state (a robot at rest that
  // may wait or start) keeps examples of each behaviour instead of one.
  Eigen::MatrixXd XYf(Xf.rows(), 2 * D);
  XYf << Xf, Yf;
  const auto idf = select_points(XYf, pb.n_f, options.selection, t.f_record);
  const auto idh = select_points(Xh, pb.n_h, options.selection, t.h_record);
  const double share_f = double(D) * pb.n_f * pb.n_f / (double(D) * pb.n_f * pb.n_f + double(F) * pb.n_h * pb.n_h);
  // f's increment outputs have a zero prior mean, so that away from the data they revert to
  // "stay where you are" (math-spec §7); absolute outputs and h keep a constant prior mean.
  gp::GpModel f0 = train_outputs(rows_of(Xf, idf), rows_of(Yf, idf), options, fspec, t.f_record.nlml, progress, 0.0, share_f, "f");
  gp::GpModel h0 = train_outputs(rows_of(Xh, idh), rows_of(Yh, idh), options, hspec, t.h_record.nlml, progress, share_f, 1.0, "h");
  // The demonstration of each chosen point (the style's noise calibration and κ's folds).
  std::vector<int> gf, gh;
  if (styled) {
    for (int k : idf) gf.push_back(group_f[static_cast<size_t>(k)]);
    for (int k : idh) gh.push_back(group_h[static_cast<size_t>(k)]);
    // With a style state, f's joint outputs and h are regressions across demonstrations: their
    // noise is what they make on a demonstration they have not seen.
    std::vector<char> wf(static_cast<size_t>(D), 0), wh(static_cast<size_t>(F), 1);
    for (Eigen::Index a = 0; a < Dq; ++a) wf[static_cast<size_t>(a)] = 1;
    gp::GpHyper hf = f0.hyper(), hh = h0.hyper();
    calibrate_noise(f0.inputs(), f0.targets(), gf, wf, hf, f0.mean());
    calibrate_noise(h0.inputs(), h0.targets(), gh, wh, hh, h0.mean());
    if (options.recording_noise && seq.raw_obs.size() == seq.state.size() && seq.raw_joints.size() == seq.state.size())
      add_recording_noise(seq, Dq, hf, hh);
    f0 = f0.with_hyper(std::move(hf));
    h0 = h0.with_hyper(std::move(hh));
  }
  if (i_rate >= 0 && options.rate_noise > 0) {
    // A random walk of the rate (TrainOptions::rate_noise): ρ's (static) output of f gets the
    // noise sd σ = X·ρ̄·√ρ̄ per step, so that after the K = 1/ρ̄ steps of a mean motion ρ's sd is
    // X·ρ̄ whatever the step period (the walk's variance grows by σ² per step).
    gp::GpHyper hf = f0.hyper();
    hf.log_sn(i_rate) = std::max(hf.log_sn(i_rate), std::log(rate_walk_step_sd(options.rate_noise, rbar)));
    f0 = f0.with_hyper(std::move(hf));
    t.rate_walk = options.rate_noise;
  }
  auto f = std::make_shared<const gp::GpModel>(std::move(f0));
  auto h = std::make_shared<const gp::GpModel>(std::move(h0));
  // TrainOptions::sparse: the pool's targets as the FITC models (and the calibration's folds) use them.
  const Eigen::MatrixXd Yf_pool = options.sparse ? pool_targets(*f, Yf) : Eigen::MatrixXd();
  const Eigen::MatrixXd Yh_pool = options.sparse ? pool_targets(*h, Yh) : Eigen::MatrixXd();
  if (options.sparse) {
    // FITC (gp_model.hpp): the chosen points become inducing inputs conditioned on the whole
    // pool, so the step costs what they cost while the posterior uses every datum. The
    // hyper-parameters and the style's noise calibration are the exact model's on the chosen
    // points; κ and the gate's scale below are calibrated on sparse fold models.
    report(progress, 0.9, "condition the inducing points on the whole pool (FITC)");
    f = std::make_shared<const gp::GpModel>(gp::GpModel::fitc(f->inputs(), Xf, Yf_pool, f->hyper(), f->mean()));
    h = std::make_shared<const gp::GpModel>(gp::GpModel::fitc(h->inputs(), Xh, Yh_pool, h->hyper(), h->mean()));
  }
  // The task's filter, built again when κ changes h. Rate modes (TrainOptions::rate_modes_walk)
  // are part of the filter the calibration runs, so κ and the gate's scale are those of the
  // filter tandemd runs; the progressive update is stored with it (the calibration's fold models
  // take only the rate modes: it runs the plain update).
  const filter::RateModes rate_modes =
      modes > 1 ? two_rate_modes(static_cast<int>(i_rate), rbar, options.rate_noise, options.rate_modes_walk,
                                 options.rate_modes_up, options.rate_modes_down)
                : filter::RateModes{};
  const Eigen::VectorXd step_limit = detail::observation_step_limit(seq);
  auto make_filter = [&]() {
    auto fm = std::make_shared<filter::GpAdfModel>(f, h, targets, adv_in);
    fm->set_rate_modes(rate_modes);
    fm->set_progressive(options.progressive);
    fm->set_observation_step_limit(step_limit);
    return std::shared_ptr<const filter::GpAdfModel>(std::move(fm));
  };
  t.filter = make_filter();
  initial_belief(first, options, L, t.initial_mean, t.initial_cov);
  if (styled && options.calibration_folds >= 2 && static_cast<int>(seq.state.size()) >= options.calibration_folds) {
    const detail::SparsePool pool{Xf, Yf_pool, Xh, Yh_pool, group_f, group_h};
    const Calibration c =
        calibrate_inflation(*t.filter, targets, gf, gh, seq, first, options, L, options.sparse ? &pool : nullptr);
    t.noise_inflation = c.kappa;
    t.calibration_nis_before = c.nis_before;
    t.calibration_nis_after = c.nis_after;
    t.nis_scale = c.nis_scale;
    t.novelty_variance = c.r_variance;
    t.novelty_autocorrelation = c.r_autocorrelation;
    if (c.kappa != 1.0) {
      gp::GpHyper hh = h->hyper();
      hh.log_sn.array() += 0.5 * std::log(c.kappa);
      h = std::make_shared<const gp::GpModel>(h->with_hyper(std::move(hh)));
      t.filter = make_filter();
    }
  }
  report(progress, 1.0, "done");
  return t;
}

TaskModel train_task(const std::string& label, const std::vector<io::Demonstration>& human,
                     const std::vector<io::Demonstration>& robot, double period,
                     const TrainOptions& options, const Progress& progress) {
  auto sub = [&](double a, double b) -> Progress {
    if (!progress) return {};
    return [=](double f, const std::string& s) { progress(a + (b - a) * f, s); };
  };
  TrainOptions o = options;
  if (o.style == kStyleAuto) o.style = auto_style_dims(static_cast<int>(human.size()));
  const GridSequences seq = encode_demonstrations(human, robot, period, o, sub(0.0, 0.4));
  return fit_task(label, seq, o, sub(0.4, 1.0));
}

Bundle train_bundle(const io::Manifest& m, const TrainOptions& options, const std::string& command,
                    const Progress& progress) {
  require(options.validate().empty(), "training options: " + options.validate());
  TrainOptions o = options;
  if (o.style == kStyleAuto) {  // one state layout for every task: from the smallest task
    int fewest = 1 << 30;
    for (size_t t = 0; t < m.tasks.size(); ++t) fewest = std::min(fewest, static_cast<int>(m.tasks[t].files.size()));
    o.style = auto_style_dims(fewest);
  }
  Bundle b;
  b.human_dofs = m.human_names;
  b.robot_dofs = m.robot_names;
  b.human_unit = m.human_unit;
  b.robot_unit = m.robot_unit;
  b.layout = o.layout(static_cast<int>(m.robot_names.size()), 0);  // the style is resolved above
  b.period = m.sampling_period * options.stride;
  const size_t T = m.tasks.size();
  for (size_t t = 0; t < T; ++t) {
    const io::PairedDemonstrations p = io::load_task(m, static_cast<int>(t));
    const std::string label = m.tasks[t].label;
    Progress sub;
    if (progress)
      sub = [&, t](double f, const std::string& s) {
        progress((double(t) + f) / double(T), "task '" + label + "': " + s);
      };
    b.tasks.push_back(train_task(label, p.human, p.robot, m.sampling_period, o, sub));
    for (const auto& f : m.tasks[t].files) b.provenance.inputs.push_back(describe_input(f));
  }
  b.provenance.inputs.insert(b.provenance.inputs.begin(), describe_input(m.path));
  b.provenance.tool = std::string("tandem ") + TANDEM_VERSION;
  b.provenance.command = command;
  b.provenance.created_utc = utc_now();
  TrainingSettings& s = b.training;
  s.budget_us = options.budget_us;
  s.max_points = options.max_points;
  s.stride = options.stride;
  s.ns_per_flop = options.cost.ns_per_flop;
  s.ns_per_exp = options.cost.ns_per_exp;
  s.overhead_us = options.cost.overhead_us;
  s.gpmp_grid = options.gpmp.grid;
  s.gpmp_restarts = options.gpmp.restarts;
  s.gp_restarts = options.gp.restarts;
  s.shared_length_scales = options.shared_length_scales;
  s.sparse = options.sparse;
  b.check();
  return b;
}

}  // namespace tandem::model
