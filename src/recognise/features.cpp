#include "tandem/recognise/features.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "tandem/core/error.hpp"

namespace tandem::recognise {

std::string FeatureOptions::validate() const {
  if (!(std::isfinite(length) && length > 0.0)) return "window length must be finite and > 0";
  if (unit == WindowUnit::fraction && length > 1.0)
    return "window fraction must be in (0, 1], got " + std::to_string(length);
  if (points < 2) return "window needs at least 2 feature points, got " + std::to_string(points);
  if (points > 1000) return "window has too many feature points (> 1000)";
  if (!(path_quantile >= 0.0 && path_quantile <= 1.0)) return "path_quantile must be in [0, 1]";
  if (!(std::isfinite(min_step) && min_step >= 0.0)) return "min_step must be finite and >= 0";
  return "";
}

std::string FeatureWindow::validate() const {
  if (channels < 1) return "feature window: channels must be >= 1";
  if (points < 2 || points > 1000) return "feature window: points must be in [2, 1000]";
  if (!(std::isfinite(path_length) && path_length > 0.0))
    return "feature window: path_length must be finite and > 0";
  if (!(std::isfinite(min_step) && min_step >= 0.0))
    return "feature window: min_step must be finite and >= 0";
  if (!std::isfinite(length) || !std::isfinite(path_quantile) || !std::isfinite(nominal_seconds) ||
      !std::isfinite(typical_duration))
    return "feature window: provenance values must be finite";
  return "";
}

double path_length_within(const io::Demonstration& demo, double seconds, double min_step) {
  const int T = demo.samples();
  if (T == 0) return 0.0;
  double s = 0.0;
  Eigen::VectorXd anchor = demo.position.row(0).transpose();
  for (int k = 1; k < T; ++k) {
    Eigen::VectorXd y = demo.position.row(k).transpose();
    bool last = false;
    if (demo.time(k) > seconds) {
      const double lam = (seconds - demo.time(k - 1)) / (demo.time(k) - demo.time(k - 1));
      y = demo.position.row(k - 1).transpose() +
          lam * (demo.position.row(k) - demo.position.row(k - 1)).transpose();
      last = true;
    }
    const double seg = (y - anchor).norm();
    if (seg > 0.0 && seg >= min_step) {
      s += seg;
      anchor = y;
    }
    if (last) break;
  }
  return s;
}

FeatureWindow calibrate_window(const std::vector<io::Demonstration>& demos,
                               const FeatureOptions& options) {
  const std::string why = options.validate();
  require(why.empty(), "feature options: " + why);
  require(!demos.empty(), "feature window: no demonstrations to calibrate from");
  const int F = demos.front().n_dof();
  std::vector<double> durations;
  for (const auto& d : demos) {
    require(d.n_dof() == F, "feature window: '" + d.source + "' has " +
                                std::to_string(d.n_dof()) + " channels, expected " +
                                std::to_string(F));
    require(d.samples() >= 2 && d.position.allFinite() && d.time.allFinite(),
            "feature window: '" + d.source + "' has fewer than 2 samples or non-finite values");
    durations.push_back(d.duration());
  }
  require(F >= 1, "feature window: demonstrations have no channels");
  std::sort(durations.begin(), durations.end());
  const size_t n = durations.size();
  const double typical = n % 2 ? durations[n / 2] : 0.5 * (durations[n / 2 - 1] + durations[n / 2]);

  FeatureWindow w;
  w.channels = F;
  w.points = options.points;
  w.relative_to_start = options.relative_to_start;
  w.min_step = options.min_step;
  w.unit = options.unit;
  w.length = options.length;
  w.path_quantile = options.path_quantile;
  w.typical_duration = typical;
  w.nominal_seconds = options.unit == WindowUnit::seconds ? options.length : options.length * typical;

  std::vector<double> paths;
  for (const auto& d : demos) {
    // The nominal window must hold at least two samples of every demonstration.
    const double dt = d.samples() > 1 ? d.time(1) - d.time(0) : 0.0;
    require(w.nominal_seconds >= dt,
            "feature window too short: the nominal window (" + std::to_string(w.nominal_seconds) +
                " s) holds fewer than 2 samples of '" + d.source + "'");
    paths.push_back(path_length_within(d, w.nominal_seconds, options.min_step));
  }
  std::sort(paths.begin(), paths.end());
  // Linear-interpolation quantile (type 7).
  const double pos = options.path_quantile * static_cast<double>(paths.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, paths.size() - 1);
  w.path_length = paths[lo] + (pos - static_cast<double>(lo)) * (paths[hi] - paths[lo]);
  require(w.path_length > 0.0 && std::isfinite(w.path_length),
          "feature window too short: the demonstrations travel no path within the nominal window "
          "of " + std::to_string(w.nominal_seconds) + " s");
  return w;
}

FeatureTracker::FeatureTracker(const FeatureWindow& window)
    : channels_(window.channels),
      points_(window.points),
      start_(Eigen::VectorXd::Zero(window.channels)),
      anchor_(Eigen::VectorXd::Zero(window.channels)),
      features_(Eigen::VectorXd::Zero(window.dim())) {
  const std::string why = window.validate();
  require(why.empty(), why);
}

bool FeatureTracker::fits(const FeatureWindow& window) const {
  return channels_ == window.channels && points_ == window.points;
}

void FeatureTracker::reset() {
  start_.setZero();
  anchor_.setZero();
  features_.setZero();
  travelled_ = 0.0;
  next_ = 0;
  samples_ = 0;
}

double FeatureTracker::progress(const FeatureWindow& window) const {
  if (complete()) return 1.0;
  return std::min(1.0, travelled_ / window.path_length);
}

void FeatureTracker::add(const FeatureWindow& window, const Eigen::Ref<const Eigen::VectorXd>& y) {
  if (complete()) return;
  const int F = channels_;
  ++samples_;
  if (samples_ == 1) {
    start_ = y;
    anchor_ = y;
    next_ = 1;
  } else {
    const double seg = (y - anchor_).norm();
    if (seg > 0.0 && seg >= window.min_step) {
      const double step = window.path_length / (points_ - 1);
      while (next_ < points_) {
        const double s_j = step * next_;
        if (s_j > travelled_ + seg) break;
        const double lam = (s_j - travelled_) / seg;
        for (int c = 0; c < F; ++c) {
          const double v = anchor_(c) + lam * (y(c) - anchor_(c));
          features_(next_ * F + c) = window.relative_to_start ? v - start_(c) : v;
        }
        ++next_;
      }
      travelled_ += seg;
      anchor_ = y;
      // Rounding in the running sum must not leave the last point unreached.
      if (next_ == points_ - 1 && travelled_ >= window.path_length * (1.0 - 1e-12)) {
        for (int c = 0; c < F; ++c)
          features_(next_ * F + c) = window.relative_to_start ? y(c) - start_(c) : y(c);
        ++next_;
      }
    }
  }
  // Point 0 is the first observation; unreached points hold the latest one.
  if (samples_ == 1)
    for (int c = 0; c < F; ++c) features_(c) = window.relative_to_start ? 0.0 : y(c);
  for (int j = next_; j < points_; ++j)
    for (int c = 0; c < F; ++c)
      features_(j * F + c) = window.relative_to_start ? y(c) - start_(c) : y(c);
}

Eigen::VectorXd stream_features(const FeatureWindow& window, const Eigen::MatrixXd& positions,
                                double* progress) {
  const std::string why = window.validate();
  require(why.empty(), why);
  require(positions.cols() == window.channels,
          "stream has " + std::to_string(positions.cols()) + " channels, the window expects " +
              std::to_string(window.channels));
  require(positions.rows() >= 2, "observation window too short: need at least 2 samples, got " +
                                     std::to_string(positions.rows()));
  require(positions.allFinite(), "observation stream contains NaN or Inf");
  FeatureTracker tr(window);
  for (Eigen::Index k = 0; k < positions.rows(); ++k) tr.add(window, positions.row(k).transpose());
  if (progress) *progress = tr.progress(window);
  return tr.features();
}

}  // namespace tandem::recognise
