// `tandem evaluate`, the speed part (issue 16): a person faster or slower than the
// demonstrations, and one whose speed changes within the motion (a sinusoidal modulation, a
// ramp, a stop in the middle), seen at every sample and at every 5th. tandem's filter and
// iProMP (phase estimated) against iProMP told the person's true progress: the reference of
// what the observations allow, not a competitor.
#include <algorithm>
#include <cstdio>
#include <initializer_list>
#include <string>
#include <utility>
#include <vector>

#include "evaluation_internal.hpp"
#include "tandem/eval/online_harness.hpp"
#include "tandem/eval/true_phase_predictor.hpp"

namespace tandem::eval::detail {

std::vector<SpeedProfile> speed_profiles(const EvaluationOptions& o) {
  std::vector<SpeedProfile> p;
  for (double v : o.speed_constants) p.push_back(SpeedProfile::constant(v));
  if (o.speed_profiles) {
    p.push_back(SpeedProfile::sinusoid(0.5));
    p.push_back(SpeedProfile::ramp(0.5, 2.0));
    p.push_back(SpeedProfile::hesitation(0.5, 0.2));
  }
  return p;
}

void run_speed(const PairedSet& set, const EvaluationOptions& o, OnlinePredictor& tandem, OnlinePredictor& estimated,
               OnlinePredictor& phase_known, Out& out) {
  TruePhasePredictor told(phase_known);
  const std::vector<SpeedProfile> profiles = speed_profiles(o);
  for (int s : o.speed_strides) {
    OnlineProtocol p;
    p.stride = s;
    const std::string every = s == 1 ? "every sample" : "every " + std::to_string(s) + "th";
    // tandem at the recording's own speed, at this stride: the (a) term of the target.
    std::vector<Episode> same;
    for (const Episode& e : set.test) same.push_back(warp_episode(e, SpeedProfile::constant(1.0)));
    const OnlineMetrics base = run_online(tandem, same, p);
    for (size_t i = 0; i < profiles.size(); ++i) {
      const SpeedProfile& prof = profiles[i];
      std::vector<Episode> w;
      for (const Episode& e : set.test) w.push_back(warp_episode(e, prof));
      const std::string cond = prof.name + ", " + every;
      json extra{{"profile", prof.name}, {"stride", s}, {"set", set.part}};
      const bool constant = i < o.speed_constants.size();
      if (constant) extra["speed"] = o.speed_constants[i];
      OnlineMetrics mt, mr;
      std::vector<std::pair<std::string, EpisodeTrace>> traces;
      for (OnlinePredictor* m : std::initializer_list<OnlinePredictor*>{&tandem, &estimated, &told}) {
        std::vector<EpisodeTrace> tr;
        const OnlineMetrics r = run_online(*m, w, p, &tr);
        out.row("speed", cond, m->name(), r, extra);
        if (m == &tandem) mt = r;
        if (m == &told) mr = r;
        traces.emplace_back(m->name(), tr.front());
      }
      // Figures: the first test episode under each changing speed, at the sparsest stride.
      if (!constant && s == o.speed_strides.back()) {
        json fig = trace_json(w.front(), traces, s);
        fig["title"] = set.part + ", speed " + cond;
        out.figures["speed_" + std::to_string(i - o.speed_constants.size() + 1) + "_" + set.part] = fig;
      }
      // The target: RMSE ≤ 1.25 × max(tandem's own RMSE at 1×, the true-progress reference's on
      // this profile), both at this stride; the band's coverage in [0.90, 0.98].
      const double bound = std::max(base.rmse, mr.rmse);
      const double ratio = mt.rmse / bound;
      const bool met = ratio <= 1.25 && mt.coverage >= 0.90 && mt.coverage <= 0.98;
      out.speed_targets.push_back(json{{"set", set.part}, {"profile", prof.name}, {"stride", s}, {"rmse", mt.rmse},
                                       {"own_1x_rmse", base.rmse}, {"true_progress_rmse", mr.rmse},
                                       {"ratio", ratio}, {"coverage", mt.coverage}, {"met", met}});
      char b[200];
      std::snprintf(b, sizeof b, "speed     %-34s tandem / max(own 1x %.4f, true progress %.4f) = %.2f, coverage %.3f: %s",
                    cond.c_str(), base.rmse, mr.rmse, ratio, mt.coverage, met ? "met" : "NOT met");
      out.say(b);
    }
  }
}

}  // namespace tandem::eval::detail
