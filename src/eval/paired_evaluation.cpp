// `tandem evaluate`, the paired 2-D letters (and UCI letters 'a'): tandem's filter with its
// options and the iProMP baseline, online at each stride, under time warps, dropouts and noise.
#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "evaluation_internal.hpp"
#include "tandem/core/error.hpp"
#include "tandem/eval/command_smoother.hpp"
#include "tandem/eval/filter_bank_predictor.hpp"
#include "tandem/eval/filter_predictor.hpp"
#include "tandem/eval/online_harness.hpp"
#include "tandem/eval/promp.hpp"
#include "tandem/eval/promp_predictor.hpp"
#include "tandem/io/demonstration.hpp"
#include "tandem/model/training.hpp"

namespace tandem::eval::detail {

void run_paired(const PairedSet& set, const EvaluationOptions& o, bool with_warp, bool with_degraded, Out& out,
                bool with_speed) {
  std::vector<io::Demonstration> H, R;
  episodes_to_demonstrations(set.train, set.hnames, set.rnames, H, R);
  auto t0 = Clock::now();
  auto promp = std::make_shared<const eval::Promp>(eval::Promp::fit(H, R));
  const double promp_s = seconds_since(t0);
  t0 = Clock::now();
  const model::TrainOptions train_options = evaluation_train_options(o.letters_points, o.letters_filter_stride, o.rate_modes_walk);
  const model::TaskModel tm = model::train_task(set.part, H, R, 1.0, train_options);
  const double train_s = seconds_since(t0);
  // The speed-range option (TrainOptions::rate_range_lo/hi = 0.5, 2): a second tandem model,
  // same settings otherwise, in every row of this part beside the default one.
  model::TrainOptions wide_rate = evaluation_train_options(o.letters_points, o.letters_filter_stride, o.rate_modes_walk);
  wide_rate.rate_range_lo = 0.5;
  wide_rate.rate_range_hi = 2.0;
  t0 = Clock::now();
  const model::TaskModel tm_wide = model::train_task(set.part, H, R, 1.0, wide_rate);
  const double train_wide_s = seconds_since(t0);
  out.timing[set.part + "_train_s"] = {{"tandem", train_s}, {"tandem_rate_range", train_wide_s}, {"iProMP", promp_s}};
  {
    char b[320];
    std::snprintf(b, sizeof b,
                  "%s: trained tandem (D = %d, N_f = %d, N_h = %d; h noise x%.3f, calibration NIS %.3f -> %.3f) in %.1f s, "
                  "iProMP in %.3f s",
                  set.part.c_str(), tm.filter->state_dim(), tm.filter->f().n(), tm.filter->h().n(), tm.noise_inflation,
                  tm.calibration_nis_before, tm.calibration_nis_after, train_s, promp_s);
    out.say(b);
  }
  const int Q = static_cast<int>(set.rnames.size());
  // The state train_task built: [q | s | ρ | z] with these options (the rate after the phase).
  const model::StateLayout layout = train_options.layout(Q, static_cast<int>(H.size()));
  require(layout.dim() == tm.filter->state_dim() && layout.rate_index() >= 0,
          "evaluation: the letters model's state is not the trained layout");
  const int i_rate = layout.rate_index();
  FilterPredictor fp(tm, o.letters_filter_stride, Q, set.sample_s);
  FilterPredictor fr(tm_wide, o.letters_filter_stride, Q, set.sample_s);
  // With the progressive update (filter::ProgressiveUpdate, at most 4 sub-updates, ratio 4):
  // the wide rate prior makes the early beliefs wide, where it pays (docs/evaluation.md).
  fr.set_progressive(filter::ProgressiveUpdate{4, 4.0});
  fr.set_name("tandem GP-ADF, speed range 0.5-2 + progressive (option)");
  // The speed-bank option (FilterBankPredictor): five copies of the default filter with the
  // initial rate at 0.5, 0.71, 1, 1.41, 2 x (log-spaced over the warps' range), equal prior.
  FilterBankPredictor fb(tm, o.letters_filter_stride, Q, i_rate, {0.5, std::sqrt(0.5), 1.0, std::sqrt(2.0), 2.0},
                         {1.0, 1.0, 1.0, 1.0, 1.0}, set.sample_s);
  // The step-limiter option (FilterPredictor::set_step_limit), reported beside the raw filter:
  // the training demonstrations' largest recorded step per filter step at the mean rate.
  FilterPredictor fl(tm, o.letters_filter_stride, Q, set.sample_s);
  for (FilterPredictor* p : {&fp, &fr, &fl}) p->set_gate_settings(o.gate_false_alarm, o.gate_phase_slip);
  fb.set_gate_settings(o.gate_false_alarm, o.gate_phase_slip);
  {
    const double rbar = tm.initial_mean(i_rate), dt = o.letters_filter_stride;
    double lim = 0.0;
    for (const Episode& e : set.train) {
      const double rho = 1.0 / std::max(1.0, std::round(e.duration() / dt));
      for (int k = 1; k < e.samples(); ++k) {
        const double steps = std::max(1e-9, (e.time(k) - e.time(k - 1)) / dt);
        lim = std::max(lim, (e.robot.row(k) - e.robot.row(k - 1)).norm() / steps * rbar / rho);
      }
    }
    fl.set_step_limit(lim, i_rate, rbar);
    out.timing[set.part + "_step_limit"] = lim;
    char b[160];
    std::snprintf(b, sizeof b, "%s: step-limiter option: %.4f per step at the mean rate (training demonstrations)",
                  set.part.c_str(), lim);
    out.say(b);
  }
  PrompPredictor pe(promp, {}, false), pk(promp, {}, true);
  // The command-smoother option (CommandSmoother) over both methods alike: each correction an
  // observation makes reaches the command over the next steps, half of it at once.
  CommandSmoother fs(fp, Q, o.smoother_decay), ps(pe, Q, o.smoother_decay);
  eval::PrompOnlineOptions wide;
  wide.grid = 61;
  wide.min_scaling = 0.4;
  wide.max_scaling = 2.5;
  PrompPredictor pw(promp, wide, false);
  const std::string wide_name = "iProMP (phase estimated, grid 0.4-2.5)";

  for (int s : o.strides) {
    OnlineProtocol p;
    p.stride = s;
    std::vector<std::pair<std::string, EpisodeTrace>> traces;
    for (OnlinePredictor* m : std::initializer_list<OnlinePredictor*>{&fp, &fr, &fb, &fl, &fs, &pe, &ps, &pk}) {
      std::vector<EpisodeTrace> tr;
      out.row(set.part, every_stride(s), m->name(), run_online(*m, set.test, p, &tr), {{"stride", s}});
      if (m != &fs && m != &ps) traces.emplace_back(m->name(), tr.front());  // figures: the methods
    }
    out.figures[set.part + "_stride" + std::to_string(s)] = trace_json(set.test.front(), traces, s);
  }
  if (with_warp) {
    for (double v : o.speeds) {
      std::vector<Episode> w;
      for (const Episode& e : set.test) w.push_back(warp_episode(e, v));
      OnlineProtocol p;
      p.stride = o.warp_stride;
      char c[64];
      std::snprintf(c, sizeof c, "%.2fx, every %dth", v, o.warp_stride);
      std::vector<std::pair<std::string, EpisodeTrace>> traces;
      for (OnlinePredictor* m : std::initializer_list<OnlinePredictor*>{&fp, &fr, &fb, &fl, &fs, &pe, &ps, &pw, &pk}) {
        std::vector<EpisodeTrace> tr;
        const std::string name = m == &pw ? wide_name : m->name();
        out.row("warp", c, name, run_online(*m, w, p, &tr), {{"speed", v}, {"stride", o.warp_stride}});
        if (m != &fs && m != &ps) traces.emplace_back(name, tr.front());
      }
      if (v == 2.0 || v == 0.5) {
        char key[32];
        std::snprintf(key, sizeof key, "warp_%.1fx", v);
        out.figures[key] = trace_json(w.front(), traces, o.warp_stride);
      }
    }
  }
  if (with_speed) run_speed(set.part, {SpeedGroup{&fp, &pe, &pk, set.test}}, o, out);
  if (with_degraded) {
    const Eigen::VectorXd sigma_h = promp->noise_var().head(promp->human_dof()).cwiseSqrt();
    out.timing["sigma_h"] = std::vector<double>(sigma_h.data(), sigma_h.data() + sigma_h.size());
    std::vector<std::pair<std::string, OnlineProtocol>> conds;
    {
      OnlineProtocol p;
      p.drop_fraction = o.drop_fraction;
      p.seed = o.seed;
      char c[64];
      std::snprintf(c, sizeof c, "%.0f %% dropped", 100 * o.drop_fraction);
      conds.emplace_back(c, p);
    }
    for (double k : o.noise_levels) {
      OnlineProtocol p;
      p.noise_sd = k * sigma_h;
      p.seed = o.seed;
      char c[64];
      std::snprintf(c, sizeof c, "noise %gx sigma_H", k);
      conds.emplace_back(c, p);
    }
    for (const auto& [c, p] : conds)
      for (OnlinePredictor* m : std::initializer_list<OnlinePredictor*>{&fp, &fr, &pe})
        out.row("degraded", c, m->name(), run_online(*m, set.test, p),
                {{"drop_fraction", p.drop_fraction},
                 {"noise_sd", std::vector<double>(p.noise_sd.data(), p.noise_sd.data() + p.noise_sd.size())}});
  }
}

}  // namespace tandem::eval::detail
