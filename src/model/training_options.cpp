// TrainOptions: its checks and the state layout it asks for.
#include <algorithm>
#include <cmath>
#include <string>

#include "tandem/core/error.hpp"
#include "tandem/model/training.hpp"

namespace tandem::model {

int auto_style_dims(int demonstrations) { return std::clamp(demonstrations / 5, 1, 8); }

double rate_walk_step_sd(double drift_per_motion, double mean_rate) {
  return drift_per_motion * mean_rate * std::sqrt(std::max(mean_rate, 0.0));
}

filter::RateModes two_rate_modes(int rate_index, double mean_rate, double walk_steady, double walk_changing,
                                 double up, double down) {
  if (!(std::isfinite(mean_rate) && mean_rate > 0.0 && mean_rate <= 1.0))
    throw Error("rate modes: the mean rate must be in (0, 1] phase per step");
  if (!(walk_steady >= 0.0 && walk_changing >= walk_steady && walk_changing <= 10.0))
    throw Error("rate modes: the changing walk must be in [the steady walk, 10]");
  if (!(up > 0.0 && up <= 100.0 && down > 0.0 && down <= 100.0))
    throw Error("rate modes: the switching rates must be in (0, 100] per mean motion");
  const double s_steady = rate_walk_step_sd(walk_steady, mean_rate), s_changing = rate_walk_step_sd(walk_changing, mean_rate);
  filter::RateModes r = filter::RateModes::two(rate_index, s_changing * s_changing - s_steady * s_steady,
                                               -std::expm1(-up * mean_rate), -std::expm1(-down * mean_rate));
  r.walk[0] = walk_steady;
  r.walk[1] = walk_changing;
  return r;
}

std::string TrainOptions::validate() const {
  if (!(budget_us > 0 && std::isfinite(budget_us))) return "--budget-us must be > 0";
  if (min_points < 2 || max_points < min_points) return "max_points must be >= min_points >= 2";
  if (stride < 1) return "--stride must be >= 1";
  if (phase_rate && !phase) return "the phase rate needs the phase in the state";
  if (style != kStyleAuto && (style < 0 || style > 16)) return "--style must be 'auto' or in [0, 16]";
  if (style != 0 && !(phase && phase_rate)) return "the style state needs the phase and its rate in the state";
  if (!(std::isfinite(style_ell_floor) && style_ell_floor > 0)) return "style_ell_floor must be > 0";
  if (style_phases < 3) return "style_phases must be >= 3";
  if (!(std::isfinite(rate_range_lo) && std::isfinite(rate_range_hi) && rate_range_lo > 0 && rate_range_hi >= rate_range_lo))
    return "the rate range must be 0 < lo <= hi";
  if (!(rate_noise >= 0 && rate_noise <= 10)) return "rate_noise must be in [0, 10]";
  if (!(rate_modes_walk == 0 || (rate_modes_walk >= rate_noise && rate_modes_walk <= 10)))
    return "--rate-modes: the changing walk must be 0 (off) or in [--rate-noise, 10]";
  if (rate_modes_walk > 0 && !phase_rate) return "--rate-modes needs the phase rate in the state";
  if (!(rate_modes_up > 0 && rate_modes_up <= 100 && rate_modes_down > 0 && rate_modes_down <= 100))
    return "--rate-modes: the switching rates must be in (0, 100] per mean motion";
  if (const std::string e = progressive.validate(); !e.empty()) return "progressive." + e;
  if (calibration_folds < 0 || calibration_folds == 1) return "calibration_folds must be 0 or >= 2";
  if (calibration_iterations < 1) return "calibration_iterations must be >= 1";
  if (retrieval_points < 3) return "retrieval_points must be >= 3";
  if (!(initial_cov_floor >= 0)) return "initial_cov_floor must be >= 0";
  if (const std::string g = gpmp.validate(); !g.empty()) return "GPMP: " + g;
  if (gp.restarts < 1 || gp.max_iterations < 1) return "GP training: restarts and iterations must be >= 1";
  return cost.validate();
}

StateLayout TrainOptions::layout(int joints, int demonstrations) const {
  StateLayout l;
  l.joints = joints;
  l.velocities = velocities;
  l.phase = phase;
  l.rate = phase && phase_rate;
  l.style = style == kStyleAuto ? auto_style_dims(demonstrations) : style;
  return l;
}

}  // namespace tandem::model
