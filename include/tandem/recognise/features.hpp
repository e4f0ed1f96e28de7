#pragma once
/// @file
/// Speed-invariant features of the beginning of a human observation stream (docs/recognition.md).
///
/// Scheme: the window is a **path-length budget** L_w, not a time span. The observation stream
/// y_1, y_2, … (dim F, e.g. the wrist position) is read as a polyline; the features are the
/// positions at M points spaced evenly in travelled path length, s_j = j·L_w/(M − 1),
/// j = 0..M−1, found by linear interpolation on the polyline (layout point-major:
/// feature[j·F + c] = channel c at point j). A person who moves the same path slower or faster
/// produces the same polyline and therefore the same features; the sampling rate only matters
/// through the corners a coarser polyline cuts.
///
/// Online: each new sample extends the polyline; every feature point passed is fixed at once.
/// Until the window is complete, the points not yet reached hold the latest observation (the
/// features of a person who stops there), and `progress` = travelled/L_w says how far the
/// window is filled. Once complete, the features are frozen.
///
/// L_w is calibrated from the training demonstrations: a nominal window (seconds, or a fraction
/// of the median demonstration duration) gives each demonstration the path length it travelled
/// within that time; L_w is a low quantile of those (default 0.1), so that nearly every
/// demonstrated person completes the window within the nominal time.
///
/// Optional dead band (`min_step` > 0, observation units): a sample adds to the path only when
/// it is at least min_step away from the last counted sample, so sensor jitter at rest does not
/// fill the window.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "tandem/io/demonstration.hpp"

namespace tandem::recognise {

/// Unit of the nominal window length.
enum class WindowUnit {
  seconds,   ///< length in seconds
  fraction,  ///< length as a fraction of the median training-demonstration duration
};

/// How to build the features (validated once, by validate()).
struct FeatureOptions {
  WindowUnit unit = WindowUnit::fraction;
  double length = 0.3;         ///< nominal window: seconds, or fraction in (0, 1]
  int points = 8;              ///< M ≥ 2 feature points
  double path_quantile = 0.1;  ///< L_w = this quantile (in [0, 1]) of the training path lengths
  bool relative_to_start = false;  ///< features minus the first observation
  double min_step = 0.0;       ///< dead band [observation units], ≥ 0

  /// Empty when valid, else the reason.
  std::string validate() const;
};

/// The calibrated window (part of the immutable recognizer model).
struct FeatureWindow {
  int channels = 0;               ///< F, observation dimension
  int points = 0;                 ///< M
  double path_length = 0.0;       ///< L_w [observation units], > 0
  bool relative_to_start = false;
  double min_step = 0.0;
  // Provenance, not used online:
  WindowUnit unit = WindowUnit::fraction;
  double length = 0.0;            ///< the configured nominal length
  double path_quantile = 0.0;
  double nominal_seconds = 0.0;   ///< the nominal window in seconds at calibration
  double typical_duration = 0.0;  ///< median training duration [s]

  int dim() const { return channels * points; }  ///< F_c = M·F
  /// Empty when valid (finite, positive, dims ≥ 1), else the reason.
  std::string validate() const;
};

/// Calibrates L_w from training demonstrations (all tasks together). Throws tandem::Error when
/// the options are invalid, there are no demonstrations, their DoF counts differ, a value is not
/// finite, the nominal window holds fewer than 2 samples of the shortest demonstration ("window
/// too short"), or L_w comes out 0 (nobody moved within the window).
FeatureWindow calibrate_window(const std::vector<io::Demonstration>& demos,
                               const FeatureOptions& options);

/// Online feature extraction for one stream: the workspace side of FeatureWindow.
/// add() allocates nothing. O(M·F) per sample.
class FeatureTracker {
 public:
  explicit FeatureTracker(const FeatureWindow& window);
  /// True when sized for this window.
  bool fits(const FeatureWindow& window) const;
  /// Forgets the stream (a new person / a new attempt).
  void reset();
  /// Adds observation y (dim F). The caller checks size and finiteness first
  /// (TaskRecognizer::observe does); samples after completion are ignored.
  void add(const FeatureWindow& window, const Eigen::Ref<const Eigen::VectorXd>& y);

  int samples() const { return samples_; }    ///< observations added since reset
  double travelled() const { return travelled_; }  ///< path length counted so far
  /// The last sample counted in the path (the polyline's end; zero before the first sample).
  const Eigen::VectorXd& anchor() const { return anchor_; }
  /// travelled/L_w in [0, 1]; 1 when complete.
  double progress(const FeatureWindow& window) const;
  bool complete() const { return next_ >= points_; }
  /// Current features (dim M·F); see the file comment for unreached points.
  const Eigen::VectorXd& features() const { return features_; }

 private:
  int channels_ = 0, points_ = 0;
  Eigen::VectorXd start_, anchor_, features_;
  double travelled_ = 0.0;
  int next_ = 0, samples_ = 0;
};

/// Features of a whole stream (rows of `positions`, T×F) through a FeatureTracker. Throws
/// tandem::Error on a wrong column count, fewer than 2 rows ("window too short") or a
/// non-finite value. `progress`, when not null, receives the window's fill in [0, 1].
Eigen::VectorXd stream_features(const FeatureWindow& window, const Eigen::MatrixXd& positions,
                                double* progress = nullptr);

/// Path length travelled by a stream within its first `seconds` (linear interpolation at the
/// end), with the dead band `min_step`. O(T·F).
double path_length_within(const io::Demonstration& demo, double seconds, double min_step);

}  // namespace tandem::recognise
