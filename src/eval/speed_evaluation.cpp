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
  const size_t n = profiles.size();
  // The test set under each profile, the same for every stride.
  std::vector<std::vector<Episode>> warped(n);
  for (size_t i = 0; i < n; ++i)
    for (const Episode& e : set.test) warped[i].push_back(warp_episode(e, profiles[i]));
  // tandem at the recording's own speed is the (a) term of the target: the 1× row's run when 1 is
  // among the constant speeds, else a run of its own.
  const auto one = std::find(o.speed_constants.begin(), o.speed_constants.end(), 1.0);
  const bool one_listed = one != o.speed_constants.end();
  std::vector<Episode> same;
  if (!one_listed)
    for (const Episode& e : set.test) same.push_back(warp_episode(e, SpeedProfile::constant(1.0)));
  for (int s : o.speed_strides) {
    OnlineProtocol p;
    p.stride = s;
    const std::string every = every_stride(s);
    std::vector<OnlineMetrics> mt(n), mr(n);  // tandem's and the true-progress reference's
    for (size_t i = 0; i < n; ++i) {
      const std::vector<Episode>& w = warped[i];
      json extra{{"profile", profiles[i].name}, {"stride", s}, {"set", set.part}};
      const bool constant = i < o.speed_constants.size();
      if (constant) extra["speed"] = o.speed_constants[i];
      std::vector<std::pair<std::string, EpisodeTrace>> traces;
      for (OnlinePredictor* m : std::initializer_list<OnlinePredictor*>{&tandem, &estimated, &told}) {
        std::vector<EpisodeTrace> tr;
        const OnlineMetrics r = run_online(*m, w, p, &tr);
        out.row("speed", profiles[i].name + ", " + every, m->name(), r, extra);
        if (m == &tandem) mt[i] = r;
        if (m == &told) mr[i] = r;
        traces.emplace_back(m->name(), tr.front());
      }
      // Figures: the first test episode under each changing speed, at the sparsest stride.
      if (!constant && s == o.speed_strides.back()) {
        json fig = trace_json(w.front(), traces, s);
        fig["title"] = set.part + ", speed " + profiles[i].name + ", " + every;
        out.figures["speed_" + std::to_string(i - o.speed_constants.size() + 1) + "_" + set.part] = fig;
      }
    }
    const double base_rmse =
        one_listed ? mt[static_cast<size_t>(one - o.speed_constants.begin())].rmse : run_online(tandem, same, p).rmse;
    for (size_t i = 0; i < n; ++i) {
      // The target: RMSE ≤ 1.25 × max(tandem's own RMSE at 1×, the true-progress reference's on
      // this profile), both at this stride; the band's coverage in [0.90, 0.98].
      const double bound = std::max(base_rmse, mr[i].rmse);
      const double ratio = mt[i].rmse / bound;
      const bool met = ratio <= 1.25 && mt[i].coverage >= 0.90 && mt[i].coverage <= 0.98;
      out.speed_targets.push_back(json{{"set", set.part}, {"profile", profiles[i].name}, {"stride", s},
                                       {"rmse", mt[i].rmse}, {"own_1x_rmse", base_rmse},
                                       {"true_progress_rmse", mr[i].rmse}, {"ratio", ratio},
                                       {"coverage", mt[i].coverage}, {"met", met}});
      char b[200];
      std::snprintf(b, sizeof b, "speed     %-34s tandem / max(own 1x %.4f, true progress %.4f) = %.2f, coverage %.3f: %s",
                    (profiles[i].name + ", " + every).c_str(), base_rmse, mr[i].rmse, ratio, mt[i].coverage,
                    met ? "met" : "NOT met");
      out.say(b);
    }
  }
}

}  // namespace tandem::eval::detail
