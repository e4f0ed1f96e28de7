#include "tandem/eval/online_harness.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "tandem/core/error.hpp"
#include "tandem/io/demonstration.hpp"

namespace tandem::eval {

std::string OnlineProtocol::validate() const {
  if (stride < 1) return "stride must be at least 1";
  if (!(std::isfinite(band_z) && band_z > 0.0)) return "band_z must be positive";
  if (!(drop_fraction >= 0.0 && drop_fraction < 1.0)) return "drop_fraction must be in [0, 1)";
  if (!(noise_sd.allFinite() && (noise_sd.array() >= 0.0).all()))
    return "noise_sd must be finite and non-negative";
  return {};
}

OnlineMetrics run_online(OnlinePredictor& method, const std::vector<Episode>& episodes,
                         const OnlineProtocol& protocol, std::vector<EpisodeTrace>* traces) {
  const std::string bad = protocol.validate();
  require(bad.empty(), "online protocol: " + bad);
  require(!episodes.empty(), "online run: no episodes");
  constexpr double kLog2Pi = 1.8378770664093454836;
  OnlineMetrics m;
  double se = 0.0, nll = 0.0, jerk = 0.0, tjerk = 0.0, secs = 0.0;
  long n_cells = 0, covered = 0, n_jerk = 0;
  if (traces) traces->clear();
  for (const Episode& e : episodes) {
    const int T = e.samples();
    require(T >= 2 && e.human.rows() == T && e.robot.rows() == T && e.human.cols() >= 1 &&
                e.robot.cols() >= 1,
            "online run: episode " + e.source + " has inconsistent sizes");
    const Eigen::Index Q = e.robot.cols();
    EpisodeTrace tr;
    tr.mean.resize(T, Q);
    tr.sd.resize(T, Q);
    tr.step_seconds.resize(T);
    const Eigen::Index P = e.human.cols();
    require(protocol.noise_sd.size() == 0 || protocol.noise_sd.size() == P,
            "online run: noise_sd must be empty or have one entry per human DoF");
    Eigen::VectorXd mean(Q), sd(Q), y(P), var = Eigen::VectorXd::Zero(P);
    if (protocol.noise_sd.size()) var = protocol.noise_sd.array().square().matrix();
    std::mt19937_64 rng(protocol.seed + static_cast<unsigned long long>(m.episodes));
    std::uniform_real_distribution<double> unif(0.0, 1.0);
    std::normal_distribution<double> normal(0.0, 1.0);
    method.reset_episode(e);
    for (int k = 0; k < T; ++k) {
      // Degrade the sample before the clock starts (the same draws for every method).
      bool due = k % protocol.stride == 0;
      if (due && protocol.drop_fraction > 0.0) due = unif(rng) >= protocol.drop_fraction;
      if (due) {
        y = e.human.row(k).transpose();
        for (Eigen::Index p = 0; p < protocol.noise_sd.size(); ++p) y(p) += protocol.noise_sd(p) * normal(rng);
      }
      const auto t0 = std::chrono::steady_clock::now();
      if (due) method.observe(e.time(k), y, var);
      method.command(e.time(k), mean, sd);
      const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      require(mean.allFinite() && sd.allFinite(),
              "online run: " + method.name() + " commanded a non-finite value in " + e.source);
      tr.mean.row(k) = mean.transpose();
      tr.sd.row(k) = sd.transpose();
      tr.step_seconds(k) = dt;
      secs += dt;
      m.step_seconds_max = std::max(m.step_seconds_max, dt);
    }
    const Eigen::MatrixXd err = tr.mean - e.robot;
    se += err.squaredNorm();
    n_cells += static_cast<long>(T) * Q;
    for (int k = 0; k < T; ++k) {
      double lp = 0.0;
      for (Eigen::Index q = 0; q < Q; ++q) {
        const double s = std::max(tr.sd(k, q), 1e-9);
        covered += std::abs(err(k, q)) <= protocol.band_z * tr.sd(k, q);
        lp += -0.5 * (kLog2Pi + 2.0 * std::log(s) + err(k, q) * err(k, q) / (s * s));
      }
      nll -= lp;
      if (k >= 1) {
        m.max_jump = std::max(m.max_jump, (tr.mean.row(k) - tr.mean.row(k - 1)).norm());
        m.truth_max_jump = std::max(m.truth_max_jump, (e.robot.row(k) - e.robot.row(k - 1)).norm());
      }
    }
    const double h = e.duration() / (T - 1);
    const double h6 = std::pow(h, 6);
    for (int k = 3; k < T; ++k) {
      auto d3 = [&](const Eigen::MatrixXd& X) {
        return (X.row(k) - 3.0 * X.row(k - 1) + 3.0 * X.row(k - 2) - X.row(k - 3)).squaredNorm();
      };
      jerk += d3(tr.mean) / h6;
      tjerk += d3(e.robot) / h6;
      ++n_jerk;
    }
    m.steps += T;
    ++m.episodes;
    if (traces) traces->push_back(std::move(tr));
  }
  m.rmse = std::sqrt(se / static_cast<double>(n_cells));
  m.coverage = static_cast<double>(covered) / static_cast<double>(n_cells);
  m.nll = nll / m.steps;
  m.mean_sq_jerk = n_jerk ? jerk / n_jerk : 0.0;
  m.truth_mean_sq_jerk = n_jerk ? tjerk / n_jerk : 0.0;
  m.step_seconds_mean = secs / m.steps;
  return m;
}

namespace {

constexpr double kPi = 3.14159265358979323846;

// Row k of w's human and robot: e's linearly interpolated at recorded time t (clamped to the
// recording).
// `j` is the segment of the previous call (times must not decrease between calls).
void interpolate_at(const Episode& e, double t, int& j, Episode& w, int k) {
  const int T = e.samples();
  t = std::clamp(t, 0.0, e.duration());
  while (j + 2 < T && e.time(j + 1) < t) ++j;
  const double a = std::clamp((t - e.time(j)) / (e.time(j + 1) - e.time(j)), 0.0, 1.0);
  w.human.row(k) = (1 - a) * e.human.row(j) + a * e.human.row(j + 1);
  w.robot.row(k) = (1 - a) * e.robot.row(j) + a * e.robot.row(j + 1);
}

// The warped episode's frame: Tn samples at the recording's period, source and sizes.
Episode warped_frame(const Episode& e, int Tn, double h) {
  require(Tn >= 2, "warp: speed too high for episode " + e.source);
  Episode w;
  w.source = e.source;
  w.time = Eigen::VectorXd::LinSpaced(Tn, 0.0, h * (Tn - 1));
  w.human.resize(Tn, e.human.cols());
  w.robot.resize(Tn, e.robot.cols());
  w.phase.resize(Tn);
  w.phase_duration = e.duration();
  return w;
}

}  // namespace

Episode warp_episode(const Episode& e, double speed) {
  require(std::isfinite(speed) && speed > 0.0, "warp: speed must be positive");
  const int T = e.samples();
  require(T >= 2, "warp: episode " + e.source + " needs at least 2 samples");
  const double h = e.duration() / (T - 1);
  Episode w = warped_frame(e, static_cast<int>(std::lround((T - 1) / speed)) + 1, h);
  int j = 0;
  for (int k = 0; k < w.samples(); ++k) {
    const double t = std::min(w.time(k) * speed, e.duration());
    interpolate_at(e, t, j, w, k);
    w.phase(k) = t / e.duration();
  }
  return w;
}

SpeedProfile SpeedProfile::constant(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2fx", v);
  return {b, [v](double) { return v; }, -1.0, 0.0};
}

SpeedProfile SpeedProfile::sinusoid(double a) {
  char b[48];
  std::snprintf(b, sizeof b, "sinusoid 1%+.2g sin 2pi s", a);
  return {b, [a](double s) { return 1.0 + a * std::sin(2.0 * kPi * s); }, -1.0, 0.0};
}

SpeedProfile SpeedProfile::ramp(double from, double to) {
  char b[48];
  std::snprintf(b, sizeof b, "ramp %.2gx to %.2gx", from, to);
  return {b, [from, to](double s) { return from + (to - from) * s; }, -1.0, 0.0};
}

SpeedProfile SpeedProfile::hesitation(double at, double fraction) {
  char b[48];
  std::snprintf(b, sizeof b, "stop %.0f %% at %.0f %%", 100 * fraction, 100 * at);
  return {b, [](double) { return 1.0; }, at, fraction};
}

Episode warp_episode(const Episode& e, const SpeedProfile& profile) {
  require(static_cast<bool>(profile.speed), "warp: profile '" + profile.name + "' has no speed");
  require(std::isfinite(profile.pause_fraction) && profile.pause_fraction >= 0.0 && std::isfinite(profile.pause_at),
          "warp: profile '" + profile.name + "': the pause must be finite and not negative");
  const int T = e.samples();
  require(T >= 2, "warp: episode " + e.source + " needs at least 2 samples");
  const double D = e.duration(), h = D / (T - 1);
  // New time as a function of the progress, u(s) = D ∫₀ˢ dσ / speed(σ), by the trapezoid rule on
  // a fine grid of s (M intervals; exact for a constant speed), the pause a jump of u at pause_at.
  constexpr int M = 8192;
  const bool pause = profile.pause_fraction > 0.0 && profile.pause_at >= 0.0 && profile.pause_at <= 1.0;
  std::vector<double> s_grid, u_grid;
  s_grid.reserve(M + 3);
  u_grid.reserve(M + 3);
  auto inv_speed = [&](double s) {
    const double v = profile.speed(s);
    require(std::isfinite(v) && v > 0.0, "warp: profile '" + profile.name + "': speed must be positive and finite");
    return 1.0 / v;
  };
  double u = 0.0, prev_s = 0.0, prev_g = inv_speed(0.0);
  s_grid.push_back(0.0);
  u_grid.push_back(0.0);
  bool paused = false;
  auto add = [&](double s) {
    const double g = inv_speed(s);
    u += 0.5 * D * (s - prev_s) * (g + prev_g);
    prev_s = s;
    prev_g = g;
    s_grid.push_back(s);
    u_grid.push_back(u);
  };
  for (int i = 1; i <= M; ++i) {
    const double s = static_cast<double>(i) / M;
    if (pause && !paused && profile.pause_at < s) {
      if (profile.pause_at > prev_s) add(profile.pause_at);
      u += profile.pause_fraction * D;  // the stop: time goes on, the progress does not
      s_grid.push_back(prev_s);
      u_grid.push_back(u);
      paused = true;
    }
    add(s);
  }
  if (pause && !paused) {  // a stop at the very end
    u += profile.pause_fraction * D;
    s_grid.push_back(1.0);
    u_grid.push_back(u);
  }
  Episode w = warped_frame(e, static_cast<int>(std::lround(u / h)) + 1, h);
  int j = 0;
  size_t i = 0;
  for (int k = 0; k < w.samples(); ++k) {
    const double t = w.time(k);
    while (i + 2 < u_grid.size() && u_grid[i + 1] < t) ++i;
    const double du = u_grid[i + 1] - u_grid[i];
    const double a = du > 0.0 ? std::clamp((t - u_grid[i]) / du, 0.0, 1.0) : 1.0;
    const double s = std::clamp(s_grid[i] + a * (s_grid[i + 1] - s_grid[i]), 0.0, 1.0);
    interpolate_at(e, s * D, j, w, k);
    w.phase(k) = s;
  }
  return w;
}

std::vector<std::string> letter_pair_files(const std::string& dir, int first, int last) {
  std::vector<std::string> out;
  for (int i = first; i <= last; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "/pair_%02d.csv", i);
    out.push_back(dir + name);
  }
  return out;
}

std::vector<Episode> load_episodes(const std::vector<std::string>& paths,
                                   const std::vector<std::string>& human_columns,
                                   const std::vector<std::string>& robot_columns,
                                   const std::string& time_column, double period) {
  require(!human_columns.empty() && !robot_columns.empty(),
          "episodes: need at least one human and one robot column");
  io::CsvSchema hs;
  hs.position_columns = human_columns;
  hs.time_column = time_column;
  hs.sampling_period = period;
  io::CsvSchema rs = hs;
  rs.position_columns = robot_columns;
  std::vector<Episode> out;
  out.reserve(paths.size());
  for (const std::string& p : paths) {
    const io::Demonstration h = io::load_demonstration_csv(p, hs);
    const io::Demonstration r = io::load_demonstration_csv(p, rs);
    out.push_back(Episode{p, h.time, h.position, r.position, {}, 0.0});
  }
  return out;
}

}  // namespace tandem::eval
