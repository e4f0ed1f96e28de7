// `tandem evaluate`, the speed part (issue 16): a person faster or slower than the
// demonstrations, and one whose speed changes within the motion (a sinusoidal modulation, a
// ramp, a stop in the middle), seen at every sample and at every 5th, on the letters, Maeda's
// hand-overs (maeda_evaluation.cpp builds its groups) and the synthetic hand-over. tandem's filter and
// iProMP (phase estimated) against iProMP told the person's true progress: the reference of
// what the observations allow, not a competitor.
#include <algorithm>
#include <array>
#include <cstdio>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "evaluation_internal.hpp"
#include "tandem/core/error.hpp"
#include "tandem/eval/filter_predictor.hpp"
#include "tandem/eval/online_harness.hpp"
#include "tandem/eval/promp.hpp"
#include "tandem/eval/promp_predictor.hpp"
#include "tandem/eval/synthetic_handover.hpp"
#include "tandem/eval/true_phase_predictor.hpp"
#include "tandem/io/demonstration.hpp"
#include "tandem/model/training.hpp"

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

void run_speed(const std::string& part, const std::vector<SpeedGroup>& groups, const EvaluationOptions& o, Out& out) {
  require(!groups.empty(), "evaluate: the speed part of " + part + " has no model");
  const std::vector<SpeedProfile> profiles = speed_profiles(o);
  const size_t n = profiles.size(), G = groups.size();
  std::vector<std::unique_ptr<TruePhasePredictor>> told;
  for (const SpeedGroup& g : groups) told.push_back(std::make_unique<TruePhasePredictor>(*g.phase_known));
  const int Q = static_cast<int>(groups.front().test.front().robot.cols());
  // Each group's test set under each profile, the same for every stride.
  std::vector<std::vector<std::vector<Episode>>> warped(G, std::vector<std::vector<Episode>>(n));
  for (size_t g = 0; g < G; ++g)
    for (size_t i = 0; i < n; ++i)
      for (const Episode& e : groups[g].test) warped[g][i].push_back(warp_episode(e, profiles[i]));
  // tandem at the recording's own speed is the (a) term of the target: the 1× row's run when 1 is
  // among the constant speeds, else a run of its own.
  const auto one = std::find(o.speed_constants.begin(), o.speed_constants.end(), 1.0);
  const bool one_listed = one != o.speed_constants.end();
  for (int s : o.speed_strides) {
    OnlineProtocol p;
    p.stride = s;
    const std::string every = every_stride(s);
    std::vector<OnlineMetrics> mt(n), mr(n);  // tandem's and the true-progress reference's
    for (size_t i = 0; i < n; ++i) {
      json extra{{"profile", profiles[i].name}, {"stride", s}, {"set", part}, {"models", G}};
      const bool constant = i < o.speed_constants.size();
      if (constant) extra["speed"] = o.speed_constants[i];
      std::vector<std::pair<std::string, EpisodeTrace>> traces;
      for (int which = 0; which < 3; ++which) {
        MetricsPool pool;
        std::string name;
        for (size_t g = 0; g < G; ++g) {
          OnlinePredictor* m = which == 0 ? groups[g].tandem : which == 1 ? groups[g].estimated : told[g].get();
          name = m->name();
          std::vector<EpisodeTrace> tr;
          pool.add(run_online(*m, warped[g][i], p, &tr), Q);
          if (g == 0) traces.emplace_back(name, tr.front());
        }
        const OnlineMetrics r = pool.result();
        out.row("speed", part + " " + profiles[i].name + ", " + every, name, r, extra);
        if (which == 0) mt[i] = r;
        if (which == 2) mr[i] = r;
      }
      // Figures: the first test episode under each changing speed, at the sparsest stride.
      if (!constant && s == o.speed_strides.back()) {
        json fig = trace_json(warped[0][i].front(), traces, s);
        fig["title"] = part + ", speed " + profiles[i].name + ", " + every;
        out.figures["speed_" + std::to_string(i - o.speed_constants.size() + 1) + "_" + part] = fig;
      }
    }
    double base_rmse = 0.0;
    if (one_listed) {
      base_rmse = mt[static_cast<size_t>(one - o.speed_constants.begin())].rmse;
    } else {
      MetricsPool pool;
      for (const SpeedGroup& g : groups) {
        std::vector<Episode> same;
        for (const Episode& e : g.test) same.push_back(warp_episode(e, SpeedProfile::constant(1.0)));
        pool.add(run_online(*g.tandem, same, p), Q);
      }
      base_rmse = pool.result().rmse;
    }
    for (size_t i = 0; i < n; ++i) {
      // The target: RMSE ≤ 1.25 × max(tandem's own RMSE at 1×, the true-progress reference's on
      // this profile), both at this stride; the band's coverage in [0.90, 0.98].
      const double bound = std::max(base_rmse, mr[i].rmse);
      const double ratio = mt[i].rmse / bound;
      const bool met = ratio <= 1.25 && mt[i].coverage >= 0.90 && mt[i].coverage <= 0.98;
      out.speed_targets.push_back(json{{"set", part}, {"profile", profiles[i].name}, {"stride", s},
                                       {"rmse", mt[i].rmse}, {"own_1x_rmse", base_rmse},
                                       {"true_progress_rmse", mr[i].rmse}, {"ratio", ratio},
                                       {"coverage", mt[i].coverage}, {"met", met}});
      char b[240];
      std::snprintf(b, sizeof b, "speed     %-42s tandem / max(own 1x %.4f, true progress %.4f) = %.2f, coverage %.3f: %s",
                    (part + " " + profiles[i].name + ", " + every).c_str(), base_rmse, mr[i].rmse, ratio,
                    mt[i].coverage, met ? "met" : "NOT met");
      out.say(b);
    }
  }
}

SpeedModels::SpeedModels(const EvaluationOptions& o)
    : gate_false_alarm_(o.gate_false_alarm), gate_phase_slip_(o.gate_phase_slip) {}
SpeedModels::~SpeedModels() = default;

void SpeedModels::add(const std::vector<io::Demonstration>& H, const std::vector<io::Demonstration>& R, double dt,
                      const model::TrainOptions& options, double period, std::vector<Episode> test) {
  const model::TaskModel tm = model::train_task("task", H, R, dt, options);
  auto promp = std::make_shared<const Promp>(Promp::fit(H, R));
  const int Q = static_cast<int>(R.front().position.cols());
  auto fp = std::make_unique<FilterPredictor>(tm, period, Q);
  fp->set_gate_settings(gate_false_alarm_, gate_phase_slip_);
  owned_.push_back(std::move(fp));
  OnlinePredictor* tandem = owned_.back().get();
  owned_.push_back(std::make_unique<PrompPredictor>(promp, PrompOnlineOptions{}, false));
  OnlinePredictor* estimated = owned_.back().get();
  owned_.push_back(std::make_unique<PrompPredictor>(promp, PrompOnlineOptions{}, true));
  groups_.push_back(SpeedGroup{tandem, estimated, owned_.back().get(), std::move(test)});
}

void run_speed_handover(const EvaluationOptions& o, Out& out) {
  const auto t0 = Clock::now();
  SyntheticHandoverOptions so;
  so.demos_per_task = o.speed_handover_demos;
  const size_t n_train = static_cast<size_t>(2 * o.speed_handover_demos / 3);
  so.seed = o.seed;
  const std::vector<SyntheticDemo> demos = generate_synthetic_handover(so);
  const std::array<std::string, 7>& joints = yumi_right_arm_joints();
  const std::vector<std::string> hn{"hand_x", "hand_y", "hand_z"}, rn(joints.begin(), joints.end());
  SpeedModels models(o);
  for (const std::string& task : synthetic_handover_tasks()) {
    std::vector<Episode> train, test;
    for (const SyntheticDemo& d : demos) {
      if (d.task != task) continue;
      Episode e;
      e.source = task;
      e.time = d.time;
      e.human = d.hand;
      e.robot = d.joints;
      (train.size() < n_train ? train : test).push_back(std::move(e));
    }
    std::vector<io::Demonstration> H, R;
    episodes_to_demonstrations(train, hn, rn, H, R);
    models.add(H, R, so.period, evaluation_train_options(o.letters_points, 1, o.rate_modes_walk), so.period, std::move(test));
  }
  run_speed("handover", models.groups(), o, out);
  out.timing["speed_handover_s"] = seconds_since(t0);
}

}  // namespace tandem::eval::detail
