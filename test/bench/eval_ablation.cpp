// The letters ablation of docs/evaluation.md ("Ablation"): one variant of tandem's filter per
// run, online on the a/b letter pairs (train 1–40, test 41–50, human 'b' → robot 'a') and on the
// test humans warped in speed, through the same run_online harness and the same model settings
// as `tandem evaluate` (eval::evaluation_train_options), so its default row reproduces that
// command's "tandem GP-ADF (phase estimated)" rows. Prints one line per variant:
//   <variant> s<stride> RMSE/largest jump/coverage ... w<speed> RMSE ... 2x/1x <ratio>
// (warps at every 5th sample; 2x/1x = the 2x RMSE over the 1x one).
//
// Usage: tandem_eval_ablation [--shared-data ../shared/data] [--model FILE] [--rate-range LO HI]
//          [--progressive N:R] [--bank C,C,...] [--bank-prior P,P,...] [--smoother G]
//          [--h-noise-scale K] [--style-var-scale Z] [--rate-sd X] [--strides 5] [--speeds 0.5,1,2]
//          [--where] [--rate-noise X] [--changing-speeds]
//  --model FILE        cache of the trained model (trained and saved when missing; ~10 s; it is
//                      reused whatever the training flags: one file per set of them)
//  --rate-range LO HI  train with TrainOptions::rate_range_lo/hi (NIS recalibrated)
//  --progressive N:R   the progressive update, at most N sub-updates at ratio R
//  --bank C,...        a speed bank (eval::FilterBankPredictor) of these speeds, prior --bank-prior
//  --smoother G        eval::CommandSmoother with decay G over the filter (or the bank)
//  --h-noise-scale K   h's noise variance × K (not a trainable option: what damping would give)
//  --style-var-scale Z P_0's style block × Z
//  --rate-sd X         P_0's rate variance widened to (X ρ̄)², its correlations dropped, without
//                      recalibration
//  --rate-noise X      the rate's random walk set to X (TrainOptions::rate_noise: ρ's sd after one
//                      mean motion, relative to ρ̄; the model is trained with the default, and 0
//                      makes the rate constant; without recalibration)
//  --changing-speeds   also the sinusoid, ramp and stop profiles, and 0.4x and 3x, at --strides
//  --where             per test pair, the step of the largest commanded step (every 5th)
//  --profile           per run, the RMSE over each fifth of the motion (pooled over the pairs)
//  --no-advanced-phase train f on ξ_{k−1} instead of the advanced state (the model before
//                      TrainOptions::joints_at_advanced_phase became the default)
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "tandem/core/error.hpp"
#include "tandem/eval/command_smoother.hpp"
#include "tandem/eval/evaluation.hpp"
#include "tandem/eval/filter_bank_predictor.hpp"
#include "tandem/eval/filter_predictor.hpp"
#include "tandem/eval/online_harness.hpp"
#include "tandem/model/bundle.hpp"
#include "tandem/model/training.hpp"

using namespace tandem;
using namespace tandem::eval;

namespace {

std::vector<double> numbers(const std::string& csv) {
  std::vector<double> v;
  std::stringstream in(csv);
  for (std::string x; std::getline(in, x, ',');) v.push_back(std::stod(x));
  return v;
}

// The letters model with `tandem evaluate`'s settings (and the rate range, if asked), cached, and
// its state layout.
model::TaskModel letters_model(const std::vector<Episode>& train, const std::string& cache, double lo, double hi,
                               bool not_advanced, model::StateLayout& layout) {
  if (!cache.empty() && std::filesystem::exists(cache)) {
    model::Bundle b = model::load_bundle(cache);
    layout = b.layout;
    return b.tasks.at(0);
  }
  const std::vector<std::string> hn{"b_x", "b_y"}, rn{"a_x", "a_y"};
  std::vector<io::Demonstration> H, R;
  episodes_to_demonstrations(train, hn, rn, H, R);
  model::TrainOptions o = evaluation_train_options(300, 1);
  o.rate_range_lo = lo;
  o.rate_range_hi = hi;
  if (not_advanced) o.joints_at_advanced_phase = false;  // else tandem evaluate's setting
  model::TaskModel tm = model::train_task("letters", H, R, 1.0, o);
  layout = o.layout(2, static_cast<int>(H.size()));  // [a_x a_y | s | ρ | z], as train_task builds it
  if (!cache.empty()) {
    model::Bundle b;
    b.human_dofs = hn;
    b.robot_dofs = rn;
    b.human_unit = b.robot_unit = "1";
    b.layout = layout;
    b.period = 1.0;
    b.tasks.push_back(tm);
    b.provenance.tool = "tandem_eval_ablation";
    b.provenance.command = "tandem_eval_ablation";
    b.provenance.created_utc = "1970-01-01T00:00:00Z";
    model::save_bundle(b, cache);
  }
  return tm;
}

// RMSE over each fifth of the motion, pooled over the episodes: " [a b c d e]".
std::string profile(const std::vector<Episode>& eps, const std::vector<EpisodeTrace>& tr) {
  double se[5] = {0, 0, 0, 0, 0};
  long n[5] = {0, 0, 0, 0, 0};
  for (std::size_t e = 0; e < eps.size(); ++e) {
    const Eigen::Index T = eps[e].robot.rows();
    for (Eigen::Index k = 0; k < T; ++k) {
      const auto bin = static_cast<std::size_t>(std::min<Eigen::Index>(4, 5 * k / T));
      se[bin] += (tr[e].mean.row(k) - eps[e].robot.row(k)).squaredNorm();
      n[bin] += eps[e].robot.cols();
    }
  }
  std::string out = " [";
  char b[32];
  for (int i = 0; i < 5; ++i) {
    std::snprintf(b, sizeof b, i ? " %.4f" : "%.4f", std::sqrt(se[i] / std::max(1L, n[i])));
    out += b;
  }
  return out + "]";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"tandem letters ablation (docs/evaluation.md)"};
  std::string shared = "../shared/data", cache, progressive, bank, bank_prior, strides = "5", speeds = "0.5,1,2";
  std::vector<double> range;
  double smoother = -1, h_scale = 1, z_scale = 1, rate_sd = 0, rate_noise = -1;
  bool where = false, by_fifth = false, not_advanced = false, changing = false;
  app.add_option("--shared-data", shared, "folder of the letters data set");
  app.add_option("--model", cache, "model cache file");
  app.add_option("--rate-range", range, "train with this speed range (LO HI)")->expected(2);
  app.add_option("--progressive", progressive, "N:R, the progressive update");
  app.add_option("--bank", bank, "speed bank: speeds C,C,...");
  app.add_option("--bank-prior", bank_prior, "speed bank: prior weights (default equal)");
  app.add_option("--smoother", smoother, "command smoother decay in [0, 1)");
  app.add_option("--h-noise-scale", h_scale, "h's noise variance x K")->check(CLI::PositiveNumber);
  app.add_option("--style-var-scale", z_scale, "P_0's style block x Z")->check(CLI::PositiveNumber);
  app.add_option("--rate-sd", rate_sd, "P_0's rate sd as a multiple of the mean rate")->check(CLI::NonNegativeNumber);
  app.add_option("--strides", strides, "observe every k-th sample (comma-separated)");
  app.add_option("--speeds", speeds, "warp speeds at every 5th sample (comma-separated; empty: none)");
  app.add_flag("--where", where, "per pair, the step of the largest commanded step");
  app.add_flag("--profile", by_fifth, "per run, the RMSE over each fifth of the motion");
  app.add_flag("--no-advanced-phase", not_advanced, "train f on the previous state, not the advanced one");
  app.add_option("--rate-noise", rate_noise, "the rate's random walk: its sd after one mean motion, x the mean rate")
      ->check(CLI::NonNegativeNumber);
  std::string modes;
  app.add_option("--rate-modes", modes, "X,UP,DOWN: two rate modes (the changing one's walk X, switches per motion)");
  app.add_flag("--changing-speeds", changing,
               "also the speeds changing within the motion (sinusoid, ramp, stop) at each of --strides");
  CLI11_PARSE(app, argc, argv);
  try {
    const std::string dir = shared + "/thejose5_letters/a_b_pairs";
    const auto train = load_episodes(letter_pair_files(dir, 1, 40), {"b_x", "b_y"}, {"a_x", "a_y"});
    const auto test = load_episodes(letter_pair_files(dir, 41, 50), {"b_x", "b_y"}, {"a_x", "a_y"});
    model::StateLayout layout;
    model::TaskModel tm = letters_model(train, cache, range.empty() ? 1.0 : range[0], range.empty() ? 1.0 : range[1],
                                        not_advanced, layout);
    if (layout.dim() != tm.filter->state_dim() || layout.rate_index() < 0) throw Error("the model has no phase rate");
    const int ir = layout.rate_index();
    const auto [style_begin, style_count] = layout.style_range();
    if (rate_sd > 0) {
      const double sd = rate_sd * tm.initial_mean(ir), v = std::max(tm.initial_cov(ir, ir), sd * sd);
      tm.initial_cov.row(ir).setZero();
      tm.initial_cov.col(ir).setZero();
      tm.initial_cov(ir, ir) = v;
    }
    if (h_scale != 1) {
      gp::GpHyper hh = tm.filter->h().hyper();
      hh.log_sn.array() += 0.5 * std::log(h_scale);
      auto h = std::make_shared<const gp::GpModel>(tm.filter->h().inputs(), tm.filter->h().targets(), hh,
                                                   tm.filter->h().mean());
      tm.filter = std::make_shared<const filter::GpAdfModel>(std::make_shared<const gp::GpModel>(tm.filter->f()), h,
                                                             tm.filter->targets(), tm.filter->advanced_inputs());
    }
    if (rate_noise >= 0) {  // as TrainOptions::rate_noise does at training time (ρ̄ from m_0)
      gp::GpHyper hf = tm.filter->f().hyper();
      hf.log_sn(ir) = rate_noise > 0 ? std::log(model::rate_walk_step_sd(rate_noise, tm.initial_mean(ir))) : std::log(1e-7);
      auto f = std::make_shared<const gp::GpModel>(tm.filter->f().inputs(), tm.filter->f().targets(), hf,
                                                   tm.filter->f().mean());
      tm.filter = std::make_shared<const filter::GpAdfModel>(f, std::make_shared<const gp::GpModel>(tm.filter->h()),
                                                             tm.filter->targets(), tm.filter->advanced_inputs());
    }
    if (!modes.empty()) {  // an IMM over two rate modes (model::two_rate_modes), without recalibration
      const std::vector<double> v = numbers(modes);
      if (v.size() != 3) throw Error("--rate-modes takes X,UP,DOWN");
      const double base = rate_noise >= 0 ? rate_noise : tm.rate_walk;
      auto fm = std::make_shared<filter::GpAdfModel>(*tm.filter);
      fm->set_rate_modes(model::two_rate_modes(ir, tm.initial_mean(ir), base, v[0], v[1], v[2]));
      tm.filter = fm;
    }
    for (int i = style_begin; i < style_begin + style_count && z_scale != 1; ++i) {
      tm.initial_cov.row(i) *= std::sqrt(z_scale);
      tm.initial_cov.col(i) *= std::sqrt(z_scale);
    }
    filter::ProgressiveUpdate pu;
    if (!progressive.empty() && std::sscanf(progressive.c_str(), "%d:%lf", &pu.max_steps, &pu.ratio) != 2)
      throw Error("--progressive wants N:R");
    FilterPredictor fp(tm, 1.0, 2);
    if (pu.max_steps > 1) fp.set_progressive(pu);
    std::unique_ptr<FilterBankPredictor> fb;
    if (!bank.empty()) {
      const std::vector<double> c = numbers(bank);
      fb = std::make_unique<FilterBankPredictor>(tm, 1.0, 2, ir, c,
                                                 bank_prior.empty() ? std::vector<double>(c.size(), 1.0) : numbers(bank_prior));
      if (pu.max_steps > 1) throw Error("--progressive with --bank: not wired here");
    }
    OnlinePredictor& base = fb ? static_cast<OnlinePredictor&>(*fb) : fp;
    std::unique_ptr<CommandSmoother> sm;
    if (smoother >= 0) sm = std::make_unique<CommandSmoother>(base, 2, smoother);
    OnlinePredictor& m = sm ? static_cast<OnlinePredictor&>(*sm) : base;

    std::string line = m.name();
    char b[128];
    for (double s : numbers(strides)) {
      OnlineProtocol p;
      p.stride = static_cast<int>(s);
      std::vector<EpisodeTrace> tr;
      const OnlineMetrics r = run_online(m, test, p, &tr);
      std::snprintf(b, sizeof b, " | s%d %.4f/%.4f/%.3f", p.stride, r.rmse, r.max_jump, r.coverage);
      line += b;
      if (by_fifth) line += profile(test, tr);
      for (std::size_t e = 0; where && p.stride == 5 && e < tr.size(); ++e) {
        double best = 0;
        int kb = 0;
        for (Eigen::Index k = 1; k < tr[e].mean.rows(); ++k) {
          const double d = (tr[e].mean.row(k) - tr[e].mean.row(k - 1)).norm();
          if (d > best) best = d, kb = static_cast<int>(k);
        }
        std::printf("  %s: largest step %.4f at k = %d\n", test[e].source.c_str(), best, kb);
      }
    }
    double r1 = 0, r2 = 0;
    for (double v : speeds.empty() ? std::vector<double>{} : numbers(speeds)) {
      std::vector<Episode> w;
      for (const Episode& e : test) w.push_back(warp_episode(e, v));
      OnlineProtocol p;
      p.stride = 5;
      std::vector<EpisodeTrace> tr;
      const OnlineMetrics r = run_online(m, w, p, &tr);
      if (v == 1.0) r1 = r.rmse;
      if (v == 2.0) r2 = r.rmse;
      std::snprintf(b, sizeof b, " | w%.2f %.4f", v, r.rmse);
      line += b;
      if (by_fifth) line += profile(w, tr);
    }
    for (double st : changing ? numbers(strides) : std::vector<double>{}) {
      for (const SpeedProfile& prof : {SpeedProfile::sinusoid(0.5), SpeedProfile::ramp(0.5, 2.0),
                                       SpeedProfile::hesitation(0.5, 0.2), SpeedProfile::constant(0.4),
                                       SpeedProfile::constant(3.0)}) {
        std::vector<Episode> w;
        for (const Episode& e : test) w.push_back(warp_episode(e, prof));
        OnlineProtocol p;
        p.stride = static_cast<int>(st);
        const OnlineMetrics r = run_online(m, w, p);
        std::snprintf(b, sizeof b, " | %s s%d %.4f/%.3f", prof.name.c_str(), p.stride, r.rmse, r.coverage);
        line += b;
      }
    }
    if (r1 > 0 && r2 > 0) {
      std::snprintf(b, sizeof b, " | 2x/1x %.2f", r2 / r1);
      line += b;
    }
    std::printf("%s\n", line.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tandem_eval_ablation: %s\n", e.what());
    return 1;
  }
  return 0;
}
